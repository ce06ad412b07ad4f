#include "vilrt/vulkan/device.h"

#include <algorithm>
#include <cctype>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <fmt/format.h>

#include "vilrt/error.h"

namespace vilrt::vk {

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                              void* user) {
  static_cast<Device*>(user)->on_validation_message(int(severity), data && data->pMessage ? data->pMessage : "");
  return VK_FALSE;
}

bool has_layer(const GlobalTable& g, const char* name) {
  uint32_t n = 0;
  g.vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> ls(n);
  g.vkEnumerateInstanceLayerProperties(&n, ls.data());
  for (const auto& l : ls)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

bool has_instance_ext(const GlobalTable& g, const char* name, const char* layer = nullptr) {
  uint32_t n = 0;
  g.vkEnumerateInstanceExtensionProperties(layer, &n, nullptr);
  std::vector<VkExtensionProperties> es(n);
  g.vkEnumerateInstanceExtensionProperties(layer, &n, es.data());
  for (const auto& e : es)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// See DeviceOptions::tune_host_allocator. Process-wide and idempotent; false where not glibc.
bool tune_host_allocator() {
#if defined(__GLIBC__)
  static const bool done = [] {
    return mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 64 << 20) == 1;
  }();
  return done;
#else
  return false;
#endif
}

VkInstance make_instance(const GlobalTable& g, bool validation, bool debug_utils, void* user, VkDebugUtilsMessengerCreateInfoEXT* mci) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "vilrt";
  app.pEngineName = "vilrt";
  uint32_t api = VK_API_VERSION_1_1;
  if (g.vkEnumerateInstanceVersion) {
    uint32_t v = 0;
    if (g.vkEnumerateInstanceVersion(&v) == VK_SUCCESS && v >= VK_API_VERSION_1_3) api = VK_API_VERSION_1_3;
    else if (v >= VK_API_VERSION_1_2) api = VK_API_VERSION_1_2;
  }
  app.apiVersion = api;
  std::vector<const char*> layers, exts;
  if (validation) layers.push_back(kValidationLayer);
  if (debug_utils) exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = uint32_t(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = uint32_t(exts.size());
  ci.ppEnabledExtensionNames = exts.data();
  if (debug_utils && mci) {
    mci->sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
    mci->messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mci->messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mci->pfnUserCallback = debug_callback;
    mci->pUserData = user;
    ci.pNext = mci;  // also reports instance creation / destruction
  }
  VkInstance inst = VK_NULL_HANDLE;
  const VkResult r = g.vkCreateInstance(&ci, nullptr, &inst);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    fail(ErrorCategory::Device, "no Vulkan driver: vkCreateInstance returned VK_ERROR_INCOMPATIBLE_DRIVER (no ICD installed?)");
  check(r, "vkCreateInstance");
  return inst;
}

std::vector<VkPhysicalDevice> physical_devices(const InstanceTable& vi, VkInstance inst) {
  uint32_t n = 0;
  const VkResult r = vi.vkEnumeratePhysicalDevices(inst, &n, nullptr);
  if (r == VK_ERROR_INITIALIZATION_FAILED) return {};  // no ICD
  check(r, "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  if (n) check(vi.vkEnumeratePhysicalDevices(inst, &n, pds.data()), "vkEnumeratePhysicalDevices");
  pds.resize(n);
  return pds;
}

}  // namespace

std::vector<PhysicalDeviceInfo> list_devices(const DeviceOptions& opts) {
  const GlobalTable g = load_loader(opts.loader_library);
  VkInstance inst = make_instance(g, false, false, nullptr, nullptr);
  std::vector<PhysicalDeviceInfo> out;
  InstanceTable vi;
  try {
    vi = InstanceTable::load(g, inst);
    const auto pds = physical_devices(vi, inst);
    for (size_t i = 0; i < pds.size(); ++i) {
      VkPhysicalDeviceProperties p{};
      vi.vkGetPhysicalDeviceProperties(pds[i], &p);
      out.push_back({int(i), p.deviceName, p.deviceType});
    }
  } catch (...) {
    if (vi.vkDestroyInstance) vi.vkDestroyInstance(inst, nullptr);
    throw;
  }
  vi.vkDestroyInstance(inst, nullptr);
  return out;
}

void Device::on_validation_message(int severity, const char* msg) {
  std::lock_guard lock(val_mutex_);
  const bool err = severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  (err ? val_.errors : val_.warnings)++;
  if (val_.messages.size() < 64) val_.messages.push_back(fmt::format("{}: {}", err ? "error" : "warning", msg));
}

ValidationStats Device::validation() const {
  std::lock_guard lock(val_mutex_);
  return val_;
}

std::shared_ptr<Device> Device::create(const DeviceOptions& opts) {
  std::shared_ptr<Device> d(new Device());
  d->gfn_ = load_loader(opts.loader_library);
  const GlobalTable& g = d->gfn_;
  d->opts_ = opts;
  const bool layer = opts.validation && has_layer(g, kValidationLayer);
  if (opts.validation && !layer && opts.require_validation)
    fail(ErrorCategory::Device, "validation requested but {} is not installed (package vulkan-validationlayers)", kValidationLayer);
  const bool dbg = layer && (has_instance_ext(g, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) ||
                             has_instance_ext(g, VK_EXT_DEBUG_UTILS_EXTENSION_NAME, kValidationLayer));
  VkDebugUtilsMessengerCreateInfoEXT mci{};
  d->instance_ = make_instance(g, layer, dbg, d.get(), &mci);
  d->ifn_ = InstanceTable::load(g, d->instance_);
  const InstanceTable& vi = d->ifn_;
  if (dbg && vi.vkCreateDebugUtilsMessengerEXT)
    check(vi.vkCreateDebugUtilsMessengerEXT(d->instance_, &mci, nullptr, &d->messenger_), "vkCreateDebugUtilsMessengerEXT");

  const auto pds = physical_devices(vi, d->instance_);
  if (pds.empty()) fail(ErrorCategory::Device, "no Vulkan device: the loader found no physical device (no ICD, or none usable)");
  std::vector<Capabilities> caps;
  for (auto pd : pds) caps.push_back(probe(vi, pd));
  auto list = [&] {
    std::string s;
    for (size_t i = 0; i < caps.size(); ++i) s += fmt::format("{}[{}] {} ({})", i ? ", " : "", i, caps[i].name, device_type_name(caps[i].type));
    return s;
  };
  int pick = -1;
  if (opts.index >= 0) {
    if (size_t(opts.index) >= pds.size())
      fail(ErrorCategory::Device, "--device {}: only {} Vulkan device(s): {}", opts.index, pds.size(), list());
    pick = opts.index;
  } else if (!opts.name.empty()) {
    for (size_t i = 0; i < caps.size() && pick < 0; ++i)
      if (lower(caps[i].name).find(lower(opts.name)) != std::string::npos) pick = int(i);
    if (pick < 0) fail(ErrorCategory::Device, "no Vulkan device named like '{}'; devices: {}", opts.name, list());
  } else {
    for (size_t i = 0; i < caps.size(); ++i) {
      if (caps[i].is_cpu() && !opts.allow_cpu_device) continue;
      if (caps[i].max_workgroup_invocations == 0) continue;  // no compute queue
      if (pick < 0 || device_type_rank(caps[i].type) < device_type_rank(caps[size_t(pick)].type)) pick = int(i);
    }
    if (pick < 0) fail(ErrorCategory::Device, "no usable Vulkan device (CPU implementations {}); devices: {}",
                       opts.allow_cpu_device ? "allowed" : "excluded", list());
  }
  d->index_ = pick;
  d->pd_ = pds[size_t(pick)];
  d->caps_ = caps[size_t(pick)];
  if (opts.tune_host_allocator && d->caps_.is_cpu()) d->host_allocator_tuned_ = tune_host_allocator();
  if (!opts.texel_buffers) d->caps_.texel_f32 = d->caps_.texel_f16 = d->caps_.texel_r32 = d->caps_.texel_r16 = false;
  if (d->caps_.max_workgroup_invocations == 0) fail(ErrorCategory::Device, "Vulkan device '{}' has no compute queue", d->caps_.name);

  // Logical device: one compute queue; 16-bit storage and float16 arithmetic when present.
  const float prio = 1.f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = d->caps_.compute_queue_family;
  qi.queueCount = 1;
  qi.pQueuePriorities = &prio;
  VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  s16.storageBuffer16BitAccess = d->caps_.fp16_storage;
  VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  f16.shaderFloat16 = d->caps_.fp16_arithmetic;
  s16.pNext = &f16;
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &s16;
  std::vector<const char*> exts;
  {
    uint32_t n = 0;
    vi.vkEnumerateDeviceExtensionProperties(d->pd_, nullptr, &n, nullptr);
    std::vector<VkExtensionProperties> es(n);
    vi.vkEnumerateDeviceExtensionProperties(d->pd_, nullptr, &n, es.data());
    auto has = [&](const char* e) {
      return std::any_of(es.begin(), es.end(), [&](const VkExtensionProperties& p) { return std::strcmp(p.extensionName, e) == 0; });
    };
    // Vulkan 1.1 devices expose 16-bit storage as core; float16/int8 needs the KHR extension before 1.2.
    if (d->caps_.api_version < VK_API_VERSION_1_2 && d->caps_.fp16_arithmetic && has(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME))
      exts.push_back(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
  }
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.pNext = &f2;
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  di.enabledExtensionCount = uint32_t(exts.size());
  di.ppEnabledExtensionNames = exts.data();
  check(vi.vkCreateDevice(d->pd_, &di, nullptr, &d->dev_), "vkCreateDevice");
  d->fn_ = DeviceTable::load(vi, d->dev_);
  d->fn_.vkGetDeviceQueue(d->dev_, d->caps_.compute_queue_family, 0, &d->queue_);

  d->allocator_ = std::make_unique<Allocator>(vi, d->fn_, d->pd_, d->dev_, d->caps_, 64ull << 20, opts.fail_allocation_after);
  d->cache_ = std::make_unique<PipelineCache>(d->fn_, d->dev_, d->caps_);
  d->pipelines_ = std::make_unique<PipelineLibrary>(d->fn_, d->dev_, *d->cache_);
  return d;
}

Device::~Device() {
  if (dev_ && fn_.vkDeviceWaitIdle) fn_.vkDeviceWaitIdle(dev_);
  pipelines_.reset();
  cache_.reset();
  allocator_.reset();
  for (auto p : pools_) fn_.vkDestroyDescriptorPool(dev_, p, nullptr);
  if (dev_) {
    if (fn_.vkDestroyDevice) fn_.vkDestroyDevice(dev_, nullptr);
    else if (ifn_.vkGetDeviceProcAddr) {  // the device table failed to load: destroy through the instance
      if (auto f = reinterpret_cast<PFN_vkDestroyDevice>(ifn_.vkGetDeviceProcAddr(dev_, "vkDestroyDevice"))) f(dev_, nullptr);
    }
  }
  if (messenger_ && ifn_.vkDestroyDebugUtilsMessengerEXT) ifn_.vkDestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
  if (instance_ && ifn_.vkDestroyInstance) ifn_.vkDestroyInstance(instance_, nullptr);
}

std::vector<VkDescriptorSet> Device::allocate_sets(uint32_t count) {
  std::lock_guard lock(pool_mutex_);
  std::vector<VkDescriptorSet> sets(count);
  if (count == 0) return sets;
  std::vector<VkDescriptorSetLayout> layouts(count, pipelines_->set_layout());
  auto try_pool = [&](VkDescriptorPool pool) {
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pool;
    ai.descriptorSetCount = count;
    ai.pSetLayouts = layouts.data();
    return fn_.vkAllocateDescriptorSets(dev_, &ai, sets.data());
  };
  auto remember = [&](VkDescriptorPool pool) {
    for (VkDescriptorSet s : sets) set_pool_[s] = pool;
    return sets;
  };
  if (!pools_.empty()) {
    const VkResult r = try_pool(pools_.back());
    if (r == VK_SUCCESS) return remember(pools_.back());
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) check(r, "vkAllocateDescriptorSets");
  }
  const uint32_t cap = std::max(opts_.descriptor_sets, count);
  VkDescriptorPoolSize sizes[3] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, cap},
                                   {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, cap * kMaxBuffers},
                                   {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, cap * kMaxBuffers}};
  VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  pi.maxSets = cap;
  pi.poolSizeCount = 3;
  pi.pPoolSizes = sizes;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  check(fn_.vkCreateDescriptorPool(dev_, &pi, nullptr, &pool), "vkCreateDescriptorPool");
  pools_.push_back(pool);
  check(try_pool(pool), "vkAllocateDescriptorSets");
  return remember(pool);
}

void Device::free_sets(const std::vector<VkDescriptorSet>& sets) {
  std::lock_guard lock(pool_mutex_);
  // Each set goes back to the pool it came from (freeing it against another pool is invalid usage).
  for (VkDescriptorSet s : sets) {
    const auto it = s ? set_pool_.find(s) : set_pool_.end();
    if (it == set_pool_.end()) continue;
    fn_.vkFreeDescriptorSets(dev_, it->second, 1, &s);
    set_pool_.erase(it);
  }
}

void Device::submit_and_wait(VkCommandBuffer cmd, VkFence fence, bool* queued) {
  if (lost_) fail(ErrorCategory::Device, "Vulkan device '{}' was lost; rebuild the context", caps_.name);
  std::lock_guard lock(queue_mutex_);
  const int64_t n = submits_++;
  if (n == opts_.fail_submit_after) {  // test-only injection: the fence is left as it was
    lost_ = true;
    fail(ErrorCategory::Device, "vkQueueSubmit (submission {}) on '{}' failed: {} (injected by DeviceOptions::fail_submit_after); "
         "device treated as lost", n, caps_.name, result_name(VK_ERROR_DEVICE_LOST));
  }
  check(fn_.vkResetFences(dev_, 1, &fence), "vkResetFences");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  if (queued) *queued = true;
  VkResult r = fn_.vkQueueSubmit(queue_, 1, &si, fence);
  if (r == VK_SUCCESS) r = fn_.vkWaitForFences(dev_, 1, &fence, VK_TRUE, opts_.submit_timeout_ns);
  if (r == VK_SUCCESS) return;
  lost_ = true;
  if (r == VK_TIMEOUT)
    fail(ErrorCategory::Device, "Vulkan submission on '{}' did not finish within {} s; device treated as lost",
         caps_.name, double(opts_.submit_timeout_ns) * 1e-9);
  fail(ErrorCategory::Device, "vkQueueSubmit/vkWaitForFences (submission {}) on '{}' failed: {}", n, caps_.name, result_name(r));
}

}  // namespace vilrt::vk
