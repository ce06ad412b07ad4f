// rt::Backend over the Vulkan device layer: supports / prepare (weights, pipelines) / contexts.
#include "vilrt/vulkan/backend.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <tuple>

#include <fmt/format.h>
#include <xxhash.h>

#include "vilrt/plan/half.h"
#include "vilrt/error.h"
#include "vilrt/runtime/registry.h"
#include "vilrt/vulkan/kernels.h"
#include "vilrt/vulkan/program.h"

namespace vilrt::vk {

namespace {

// The shared devices (a cache of open devices, keyed by device_key; no configuration lives here).
// They stay open until the process ends and are never torn down at exit: the driver's exit-time
// handlers (Mesa's, LLVM's static destructors) and the loader's destructor run in an order this
// library does not control. A device destroyed by a static destructor ran after them and crashed;
// one released from an atexit handler unloaded the ICD inside the exit sequence (the thread
// sanitizer stops the process when a library it was told to ignore goes away). The OS reclaims the
// memory; a lost device is replaced in the map and freed when its last engine lets go.
std::mutex g_mutex;
std::map<std::string, std::shared_ptr<Device>>& g_devices = *new std::map<std::string, std::shared_ptr<Device>>;

std::filesystem::path cache_dir(const rt::VulkanOptions& c) {
  if (c.pipeline_cache_dir == "-") return {};
  if (!c.pipeline_cache_dir.empty()) return c.pipeline_cache_dir;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::filesystem::path(x) / "vilrt";
  if (const char* h = std::getenv("HOME"); h && *h) return std::filesystem::path(h) / ".cache" / "vilrt";
  return {};
}

// A stable key for the pipeline-cache file: model hash + every kernel's kind and spec constants.
uint64_t plan_key(const plan::Plan& p) {
  XXH64_state_t* s = XXH64_createState();
  XXH64_reset(s, 0);
  XXH64_update(s, &p.model_hash, sizeof p.model_hash);
  XXH64_update(s, &p.fp16, sizeof p.fp16);
  for (const auto& k : p.kernels) {
    const uint16_t kind = uint16_t(k.kind);
    XXH64_update(s, &kind, 2);
    for (const auto& sc : k.spec_constants) XXH64_update(s, &sc, sizeof sc);
    XXH64_update(s, &k.storage, 1);
  }
  const uint64_t h = XXH64_digest(s);
  XXH64_freeState(s);
  return h;
}

// Encoder inputs for kernel k over an arena (and a weight table), with dtype conversions.
struct KernelPlanIo {
  std::vector<std::optional<DTensor>> in;
  DTensor out;
};

}  // namespace

DeviceOptions device_options(const rt::VulkanOptions& v) {
  DeviceOptions o;
  o.index = v.device_index;
  o.name = v.device_name;
  o.validation = v.validation;
  o.require_validation = v.require_validation;
  o.allow_cpu_device = v.allow_cpu_device;
  o.loader_library = v.loader_library;
  o.descriptor_sets = v.descriptor_sets;
  o.submit_timeout_ns = v.submit_timeout_ns;
  o.texel_buffers = v.texel_buffers;
  o.tune_host_allocator = v.tune_host_allocator;
  o.fail_allocation_after = v.fail_allocation_after;
  o.fail_submit_after = v.fail_submit_after;
  return o;
}

std::string device_key(const DeviceOptions& o) {
  std::string k = fmt::format("{}|{}|{}{}{}{}{}|{}|{}|{}", o.index, o.name, int(o.validation), int(o.require_validation), int(o.allow_cpu_device),
                              int(o.texel_buffers), int(o.tune_host_allocator), o.loader_library, o.descriptor_sets, o.submit_timeout_ns);
  if (o.fail_allocation_after >= 0 || o.fail_submit_after >= 0)  // a fault-injecting device is never shared with others
    k += fmt::format("|fail {} {}", o.fail_allocation_after, o.fail_submit_after);
  return k;
}

std::shared_ptr<Device> shared_device(const rt::VulkanOptions& v) {
  const DeviceOptions o = device_options(v);
  const std::string key = device_key(o);
  std::lock_guard l(g_mutex);
  auto it = g_devices.find(key);
  if (it != g_devices.end() && !it->second->lost()) return it->second;
  auto d = Device::create(o);
  g_devices[key] = d;
  return d;
}

shaders::Precision kernel_precision(const plan::Plan& p, uint32_t k, const Capabilities& caps) {
  const plan::Kernel& kn = p.kernels[k];
  const plan::DType out = p.bindings.at(kn.outputs.at(0)).dtype;
  if (out == plan::DType::F32) return shaders::Precision::F32;
  if (kn.accumulate == plan::DType::F16 && caps.fp16_arithmetic) return shaders::Precision::F16Arith;
  return shaders::Precision::F16Storage;
}

namespace {

// Weight lookup of the encoders: (weight index, storage dtype, packing) -> device tensor.
using WeightOf = std::function<DTensor(uint32_t, plan::DType, WeightPack)>;

// Encoder arguments for kernel k: bindings placed at arena_offset in `arena`, activations of another
// dtype converted into scratch first (dispatches appended to `pre`), then each weight in the packing
// the encoder asks for given those views (weight_pack), from `weight_of`.
KernelArgs plan_kernel_args(const plan::Plan& p, uint32_t k, const Capabilities& caps, VkBuffer arena, VkDeviceSize arena_offset,
                            const WeightOf& weight_of, EncodeEnv& env, std::vector<Dispatch>& pre) {
  const plan::Kernel& kn = p.kernels[k];
  const shaders::Precision prec = kernel_precision(p, k, caps);
  const plan::DType sdt = storage_of(prec);
  KernelArgs a{kn, prec, {}, binding_tensor(p.bindings.at(kn.outputs.at(0)), arena, arena_offset)};
  const bool is_convert = kn.kind == plan::KernelKind::Reorder || kn.kind == plan::KernelKind::Copy;
  for (size_t i = 0; i < kn.operands.size(); ++i) {
    const auto& o = kn.operands[i];
    if (o.type == plan::Operand::Type::None) { a.in.emplace_back(std::nullopt); continue; }
    if (o.type == plan::Operand::Type::Weight) {  // placeholder until the activations are known
      a.in.emplace_back(dense_tensor(VK_NULL_HANDLE, 0, p.weight_refs.at(o.index).shape, sdt));
      continue;
    }
    DTensor t = binding_tensor(p.bindings.at(o.index), arena, arena_offset);
    if (t.dtype != sdt && !is_convert) {  // FP32-island boundary without a reorder: convert at load
      const plan::Binding& b = p.bindings[o.index];
      // in the binding's layout (NC4HW4 stays NC4HW4, so texel paths still apply)
      const plan::Layout lay = b.layout == plan::Layout::NC4HW4 && b.shape.size() == 4 ? b.layout : plan::Layout::Plain;
      DTensor c = env.scratch({plan::dense_elements(lay, b.shape)}, sdt);
      c = dense_tensor(c.buffer, c.byte_offset, b.shape, sdt, lay);
      pre.push_back(make_copy(t, c, env, fmt::format("{}.in{}.convert", kn.name, i)));
      t = c;
    }
    a.in.emplace_back(t);
  }
  for (size_t i = 0; i < kn.operands.size(); ++i)
    if (kn.operands[i].type == plan::Operand::Type::Weight) a.in[i] = weight_of(kn.operands[i].index, sdt, weight_pack(a, i, caps));
  if (a.out.dtype != sdt && !is_convert) fail(ErrorCategory::Internal, "kernel '{}': output dtype differs from its variant", kn.name);
  return a;
}

std::vector<Dispatch> encode_plan_kernel(const plan::Plan& p, uint32_t k, const Capabilities& caps, VkBuffer arena,
                                         VkDeviceSize arena_offset, const WeightOf& weight_of, EncodeEnv& env) {
  const plan::Kernel& kn = p.kernels[k];
  std::vector<Dispatch> pre;
  const KernelArgs a = plan_kernel_args(p, k, caps, arena, arena_offset, weight_of, env, pre);
  std::vector<Dispatch> ds;
  try {
    ds = encode_kernel(a, env);
  } catch (const Error& e) {  // e.g. an attribute of the wrong kind: name the kernel by index too
    if (e.category() != ErrorCategory::InvalidModel) throw;
    fail(ErrorCategory::InvalidModel, "kernel {} {}", k, e.message());
  }
  pre.insert(pre.end(), std::make_move_iterator(ds.begin()), std::make_move_iterator(ds.end()));
  tile_grid(pre, caps.max_workgroup_count);  // the input conversions too
  for (const Dispatch& d : pre) {  // device limits, checked at load
    for (int i = 0; i < 3; ++i)
      if (d.groups[size_t(i)] == 0 || d.groups[size_t(i)] > caps.max_workgroup_count[size_t(i)])
        unsupported(kn, fmt::format("dispatch '{}' needs {} workgroups in dim {} (device limit {})", d.label, d.groups[size_t(i)], i,
                                    caps.max_workgroup_count[size_t(i)]));
    for (const auto& b : d.buffers)
      if (b.range > caps.max_storage_buffer_range)
        unsupported(kn, fmt::format("a binding of {} bytes exceeds maxStorageBufferRange {}", b.range, caps.max_storage_buffer_range));
    const auto l = d.local();
    if (uint64_t(l[0]) * l[1] * l[2] > caps.max_workgroup_invocations) unsupported(kn, "workgroup larger than the device allows");
  }
  return pre;
}

// A weight placeholder in `pack` (shape only) for encoding without device memory.
DTensor weight_placeholder(const plan::Plan& p, uint32_t w, plan::DType dt, WeightPack pack) {
  return dense_tensor(VK_NULL_HANDLE, 0, {packed_weight_elements(pack, p.weight_refs.at(w).shape)}, dt);
}

std::vector<Dispatch> dry_encode(const plan::Plan& p, uint32_t k, const Capabilities& caps) {
  EncodeEnv env{caps, [](const Shape& s, plan::DType dt) { return dense_tensor(VK_NULL_HANDLE, 0, s, dt); }};
  auto weight = [&](uint32_t w, plan::DType dt, WeightPack pack) {
    return pack == WeightPack::Dense ? dense_tensor(VK_NULL_HANDLE, 0, p.weight_refs.at(w).shape, dt) : weight_placeholder(p, w, dt, pack);
  };
  return encode_plan_kernel(p, k, caps, VK_NULL_HANDLE, 0, weight, env);
}

// The (weight, dtype, packing) triples kernel k reads, decided as encode_plan_kernel decides them.
std::vector<std::tuple<uint32_t, plan::DType, WeightPack>> kernel_weights(const plan::Plan& p, uint32_t k, const Capabilities& caps) {
  std::vector<std::tuple<uint32_t, plan::DType, WeightPack>> out;
  EncodeEnv env{caps, [](const Shape& s, plan::DType dt) { return dense_tensor(VK_NULL_HANDLE, 0, s, dt); }};
  auto weight = [&](uint32_t w, plan::DType dt, WeightPack pack) {
    out.emplace_back(w, dt, pack);
    return pack == WeightPack::Dense ? dense_tensor(VK_NULL_HANDLE, 0, p.weight_refs.at(w).shape, dt) : weight_placeholder(p, w, dt, pack);
  };
  std::vector<Dispatch> pre;
  plan_kernel_args(p, k, caps, VK_NULL_HANDLE, 0, weight, env, pre);
  return out;
}

}  // namespace

std::string unsupported_reason(const plan::Plan& p, uint32_t k, const Device& dev, const rt::VulkanOptions& o) {
  const plan::Kernel& kn = p.kernels.at(k);
  if (std::find(o.cpu_kinds.begin(), o.cpu_kinds.end(), kn.kind) != o.cpu_kinds.end())
    return "kind forced onto the CPU (VulkanOptions::cpu_kinds)";
  if (!kernel_row(kn.kind)) return "no Vulkan shader for this kind";
  bool f16 = false;
  for (const auto& o : kn.operands)
    if (o.type == plan::Operand::Type::Binding) f16 |= p.bindings.at(o.index).dtype == plan::DType::F16;
  for (uint32_t o : kn.outputs) f16 |= p.bindings.at(o).dtype == plan::DType::F16;
  if (f16 && !dev.caps().fp16_storage) return "FP16 tensors need storageBuffer16BitAccess, which the device lacks";
  try {
    dry_encode(p, k, dev.caps());
  } catch (const Error& e) {
    if (e.category() == ErrorCategory::Unsupported) return e.message();
    throw;
  }
  return "";
}

std::vector<KernelImpl> kernel_impls(const plan::Plan& p, uint32_t first, uint32_t last, const Device& dev) {
  std::vector<KernelImpl> out;
  for (uint32_t k = first; k < last && k < p.kernels.size(); ++k) {
    KernelImpl ki{k, kernel_precision(p, k, dev.caps()), {}};
    for (const Dispatch& d : dry_encode(p, k, dev.caps())) ki.dispatches.emplace_back(d.key.family, d.key.precision);
    out.push_back(std::move(ki));
  }
  return out;
}

namespace {

class VulkanSegment;

// Transfers of a device segment at view granularity. The engine's SegmentIo lists root bindings;
// with concat slices (views of one root) written by different segments, downloading a root would
// overwrite the slices another backend wrote, and a root whose last writer is this segment may
// still need the slices written elsewhere. So: upload = the engine's inputs plus every binding
// (or sub-view) read here and written outside; download = exactly the bindings written here that a
// kernel outside reads (through the binding itself, an ancestor or a sub-view) or that are (in) a
// plan output.
rt::SegmentIo segment_transfers(const plan::Plan& p, uint32_t first, uint32_t last, const rt::SegmentIo& engine_io) {
  const size_t nb = p.bindings.size();
  auto ancestors = [&](uint32_t b) {
    std::vector<uint32_t> a;
    for (int32_t v = p.bindings[b].view_of; v >= 0; v = p.bindings[size_t(v)].view_of) a.push_back(uint32_t(v));
    return a;
  };
  auto related = [&](uint32_t x, uint32_t y) {  // same storage: equal, or one a view (chain) of the other
    if (x == y) return true;
    for (uint32_t a : ancestors(x)) if (a == y) return true;
    for (uint32_t a : ancestors(y)) if (a == x) return true;
    return false;
  };
  std::vector<int64_t> writer(nb, -1);  // kernel writing each binding (plan I/O: -1)
  for (uint32_t k = 0; k < p.kernels.size(); ++k)
    for (uint32_t o : p.kernels[k].outputs) writer[o] = k;
  std::vector<bool> up(nb, false), down(nb, false), holds_input(nb, false);
  for (const auto& t : p.inputs)
    for (uint32_t s = 0; s < nb; ++s) holds_input[s] = holds_input[s] || related(t.binding, s);
  (void)engine_io;  // the engine lists roots; this analysis works per view (see above)
  for (uint32_t k = first; k < last; ++k)
    for (const auto& op : p.kernels[k].operands) {
      if (op.type != plan::Operand::Type::Binding) continue;
      for (uint32_t s = 0; s < nb; ++s) {
        if (!related(op.index, s)) continue;
        const int64_t w = writer[s];
        if (w >= int64_t(first) && w < int64_t(last)) continue;
        if (w < 0 && !holds_input[s]) continue;  // never written (a concat root): its views carry the data
        const auto anc = ancestors(op.index);
        const bool is_ancestor = std::find(anc.begin(), anc.end(), s) != anc.end();
        up[is_ancestor ? op.index : s] = true;
      }
    }
  for (uint32_t k = first; k < last; ++k)
    for (uint32_t o : p.kernels[k].outputs) {
      bool needed = false;
      for (const auto& t : p.outputs) needed |= related(o, t.binding);
      for (uint32_t r = 0; r < p.kernels.size() && !needed; ++r) {
        if (r >= first && r < last) continue;
        for (const auto& op : p.kernels[r].operands)
          if (op.type == plan::Operand::Type::Binding && related(o, op.index)) needed = true;
      }
      down[o] = down[o] || needed;
    }
  rt::SegmentIo io;
  for (uint32_t b = 0; b < nb; ++b) {
    if (up[b] && (writer[b] < int64_t(first) || writer[b] >= int64_t(last))) io.host_inputs.push_back(b);
    if (down[b]) io.host_outputs.push_back(b);
  }
  return io;
}

class VulkanContext final : public rt::SegmentContext {
 public:
  explicit VulkanContext(const VulkanSegment& seg);
  ~VulkanContext() override;
  void execute(const rt::RunArgs& args) override;

 private:
  const VulkanSegment& seg_;
  std::shared_ptr<Device> dev_;
  Allocation arena_, up_, down_;
  std::vector<Allocation> scratch_;
  std::unique_ptr<Program> program_;
  std::vector<std::pair<uint32_t, std::unique_ptr<Program>>> trace_;  // VulkanOptions::trace
  std::vector<int32_t> step_kernel_;  // plan kernel of each program step, -1 for transfers
  struct Xfer { uint32_t binding; VkDeviceSize arena_off, stage_off, bytes; };
  std::vector<Xfer> ups_, downs_;
};

class VulkanSegment final : public rt::PreparedSegment {
 public:
  VulkanSegment(const plan::Plan& p, uint32_t first, uint32_t last, const rt::SegmentIo& io, const rt::BackendOptions& opts)
      : p_(p), first_(first), last_(last), io_(io), opts_(opts) {
    dev_ = shared_device(opts.vulkan);
    rt::PrepareStats st;
    std::string why;
    const CacheState cache = dev_->pipeline_cache().open(cache_dir(opts.vulkan), plan_key(p), &why);
    st.pipeline_cache = to_string(cache);
    st.cache_file = dev_->pipeline_cache().file().string();
    upload_weights();
    // Every kernel encodes (a failure here is a bug: supports() already encoded it) and its
    // pipelines are created now, in parallel, so contexts only record.
    std::vector<PipelineKey> keys;
    for (uint32_t k = first_; k < last_; ++k)
      for (const Dispatch& d : dry_encode(p_, k, dev_->caps())) keys.push_back(d.key);
    const double pc0 = dev_->pipelines().compile_seconds();
    dev_->pipelines().prepare(keys);
    st.pipeline_seconds = dev_->pipelines().compile_seconds() - pc0;
    st.pipelines = dev_->pipelines().size();
    std::string save_why;
    if (!dev_->pipeline_cache().save(&save_why)) why += (why.empty() ? "" : "; ") + save_why;
    st.cache_note = why;
    stats_ = st;
  }
  ~VulkanSegment() override { dev_->allocator().release(weights_); }

  std::unique_ptr<rt::SegmentContext> create_context() const override { return std::make_unique<VulkanContext>(*this); }
  uint64_t weight_bytes() const override { return weights_.size; }
  uint64_t context_scratch_bytes() const override { return p_.memory.arena_bytes; }
  rt::PrepareStats prepare_stats() const override { return stats_; }
  std::string describe() const override {
    size_t f32 = 0, f16s = 0, f16a = 0;
    for (uint32_t k = first_; k < last_; ++k) {
      const auto pr = kernel_precision(p_, k, dev_->caps());
      (pr == shaders::Precision::F32 ? f32 : pr == shaders::Precision::F16Storage ? f16s : f16a)++;
    }
    return fmt::format("vulkan: {} ({}), kernels {}..{} (f32 {}, f16s {}, f16a {}), {} pipelines in {:.2f} s, pipeline cache {}, "
                       "texel buffers {}{}{}{}",
                       dev_->caps().name, device_type_name(dev_->caps().type), first_, last_, f32, f16s, f16a, stats_.pipelines,
                       stats_.pipeline_seconds, stats_.pipeline_cache, dev_->caps().texel_f32 ? "on" : "off",
                       dev_->host_allocator_tuned() ? ", host malloc thresholds fixed for the CPU driver" : "",
                       dev_->validation_enabled() ? ", validation layer on" : "",
                       stats_.cache_note.empty() ? "" : " (pipeline cache note: " + stats_.cache_note + ")");
  }

  DTensor weight(uint32_t index, plan::DType dt, WeightPack pack) const {
    auto it = weight_pos_.find({index, dt, pack});
    if (it == weight_pos_.end()) fail(ErrorCategory::Internal, "weight {} ({}) was not uploaded", index, plan::to_string(dt));
    if (pack == WeightPack::Dense) return dense_tensor(weights_.buffer, weights_.offset + it->second, p_.weight_refs[index].shape, dt);
    return dense_tensor(weights_.buffer, weights_.offset + it->second, {packed_weight_elements(pack, p_.weight_refs[index].shape)}, dt);
  }

  const plan::Plan& p_;
  uint32_t first_, last_;
  rt::SegmentIo io_;
  rt::BackendOptions opts_;
  std::shared_ptr<Device> dev_;
  rt::PrepareStats stats_;

 private:
  void upload_weights() {
    // Which (weight, dtype, packing) triples the segment's kernels read.
    std::vector<WKey> need;
    for (uint32_t k = first_; k < last_; ++k)
      for (const auto& [w, dt, pack] : kernel_weights(p_, k, dev_->caps()))
        if (!weight_pos_.count({w, dt, pack})) {
          weight_pos_[{w, dt, pack}] = 0;
          need.push_back({w, dt, pack});
        }
    VkDeviceSize total = 0;
    const VkDeviceSize al = std::max<VkDeviceSize>({dev_->caps().min_storage_offset_alignment, dev_->caps().min_texel_offset_alignment, 16});
    for (const WKey& key : need) {
      weight_pos_[key] = total;
      total += (VkDeviceSize(packed_weight_elements(key.pack, p_.weight_refs[key.w].shape)) * plan::dtype_size(key.dt) + al - 1) / al * al;
    }
    if (total == 0) return;
    auto& A = dev_->allocator();
    weights_ = A.allocate(total, MemoryUsage::Device, al);
    Allocation stage;
    uint8_t* dst = weights_.mapped;
    if (!dst) {
      stage = A.allocate(total, MemoryUsage::Upload);
      dst = stage.mapped;
    }
    for (const WKey& key : need) {
      const plan::WeightRef& r = p_.weight_refs[key.w];
      uint8_t* o = dst + weight_pos_[key];
      const uint8_t* src = p_.weights.data() + r.offset;
      const size_t n = size_t(numel(r.shape));
      if (key.pack == WeightPack::Dense && r.dtype == key.dt) {
        std::memcpy(o, src, n * plan::dtype_size(key.dt));
        continue;
      }
      std::vector<float> f(n);
      if (r.dtype == plan::DType::F32) {
        std::memcpy(f.data(), src, n * 4);
      } else {
        for (size_t i = 0; i < n; ++i) {
          uint16_t h;
          std::memcpy(&h, src + 2 * i, 2);
          f[i] = plan::half_to_float(h);
        }
      }
      if (key.pack != WeightPack::Dense) f = pack_weight(key.pack, r.shape, f);
      if (key.dt == plan::DType::F32) {
        std::memcpy(o, f.data(), f.size() * 4);
      } else {
        for (size_t i = 0; i < f.size(); ++i) {
          const uint16_t h = plan::float_to_half(f[i]);
          std::memcpy(o + 2 * i, &h, 2);
        }
      }
    }
    if (stage) {
      A.flush(stage);
      Program copy(dev_, {CopyStep{{stage.buffer, stage.offset, total}, {weights_.buffer, weights_.offset, total}, "weights"}});
      copy.run();
      A.release(stage);
    } else {
      A.flush(weights_);
    }
  }

  struct WKey {
    uint32_t w;
    plan::DType dt;
    WeightPack pack;
    bool operator<(const WKey& o) const { return std::tie(w, dt, pack) < std::tie(o.w, o.dt, o.pack); }
  };
  std::map<WKey, VkDeviceSize> weight_pos_;
  Allocation weights_;
};

VulkanContext::VulkanContext(const VulkanSegment& seg) : seg_(seg), dev_(seg.dev_) {
  auto& A = dev_->allocator();
  const plan::Plan& p = seg.p_;
  arena_ = A.allocate(std::max<uint64_t>(p.memory.arena_bytes, 16), MemoryUsage::Device, p.memory.alignment);
  const bool mapped = arena_.mapped != nullptr;
  if (mapped) std::memset(arena_.mapped, 0, arena_.size);  // NC4HW4 padding lanes start as zero
  std::vector<Step> steps;
  if (!mapped) {  // zero the arena once with a one-off fill through a copy program is not needed:
    // padding lanes are never read by the device kernels; host-visible staging carries the data.
  }
  VkDeviceSize up_bytes = 0, down_bytes = 0;
  const auto io = segment_transfers(p, seg.first_, seg.last_, seg.io_);
  for (uint32_t b : io.host_inputs) {
    ups_.push_back({b, p.bindings[b].offset, up_bytes, p.bindings[b].extent});
    up_bytes += (p.bindings[b].extent + 15) / 16 * 16;
  }
  for (uint32_t b : io.host_outputs) {
    downs_.push_back({b, p.bindings[b].offset, down_bytes, p.bindings[b].extent});
    down_bytes += (p.bindings[b].extent + 15) / 16 * 16;
  }
  if (!mapped) {
    if (up_bytes) up_ = A.allocate(up_bytes, MemoryUsage::Upload);
    if (down_bytes) down_ = A.allocate(down_bytes, MemoryUsage::Readback);
    for (const Xfer& x : ups_) {
      steps.push_back(CopyStep{{up_.buffer, up_.offset + x.stage_off, x.bytes}, {arena_.buffer, arena_.offset + x.arena_off, x.bytes}, "upload"});
      step_kernel_.push_back(-1);
    }
  }
  EncodeEnv env{dev_->caps(), [&](const Shape& s, plan::DType dt) {
                  Allocation a = A.allocate(VkDeviceSize(numel(s)) * plan::dtype_size(dt), MemoryUsage::Device);
                  scratch_.push_back(a);
                  return dense_tensor(a.buffer, a.offset, s, dt);
                }};
  auto weight = [&](uint32_t w, plan::DType dt, WeightPack pack) { return seg.weight(w, dt, pack); };
  for (uint32_t k = seg.first_; k < seg.last_; ++k)
    for (Dispatch& d : encode_plan_kernel(p, k, dev_->caps(), arena_.buffer, arena_.offset, weight, env)) {
      steps.emplace_back(std::move(d));
      step_kernel_.push_back(int32_t(k));
    }
  if (!mapped)
    for (const Xfer& x : downs_) {
      steps.push_back(CopyStep{{arena_.buffer, arena_.offset + x.arena_off, x.bytes}, {down_.buffer, down_.offset + x.stage_off, x.bytes}, "download"});
      step_kernel_.push_back(-1);
    }
  if (seg.opts_.vulkan.trace) {  // one program per kernel (transfers stay in the first / last)
    std::vector<Step> cur;
    int32_t ck = -2;
    for (size_t i = 0; i < steps.size(); ++i) {
      if (step_kernel_[i] != ck && !cur.empty() && step_kernel_[i] >= 0) {
        trace_.emplace_back(uint32_t(std::max(ck, 0)), std::make_unique<Program>(dev_, std::move(cur), true));
        cur.clear();
      }
      if (step_kernel_[i] >= 0) ck = step_kernel_[i];
      cur.push_back(std::move(steps[i]));
    }
    if (!cur.empty()) trace_.emplace_back(uint32_t(std::max(ck, 0)), std::make_unique<Program>(dev_, std::move(cur), true));
    return;
  }
  program_ = std::make_unique<Program>(dev_, std::move(steps), seg.opts_.profile && seg.opts_.vulkan.timestamps);
}

VulkanContext::~VulkanContext() {
  program_.reset();
  trace_.clear();
  auto& A = dev_->allocator();
  for (auto& a : scratch_) A.release(a);
  A.release(arena_);
  A.release(up_);
  A.release(down_);
}

void VulkanContext::execute(const rt::RunArgs& args) {
  // A lost device fails the run before any input is read (the caller's views may already be gone).
  if (dev_->lost()) fail(ErrorCategory::Device, "Vulkan device '{}' was lost; rebuild the context", dev_->caps().name);
  auto& A = dev_->allocator();
  const int64_t t0 = rt::now_ns();
  uint8_t* up = arena_.mapped ? arena_.mapped : up_.mapped;
  for (const Xfer& x : ups_) std::memcpy(up + (arena_.mapped ? x.arena_off : x.stage_off), args.binding_ptrs[x.binding], x.bytes);
  if (arena_.mapped) A.flush(arena_); else A.flush(up_);
  const int64_t t1 = rt::now_ns();
  if (!trace_.empty()) {
    for (auto& [k, prog] : trace_) {
      const int64_t a = rt::now_ns();
      prog->run();
      if (const auto& cb = seg_.opts_.vulkan.on_kernel; cb && arena_.mapped) {
        A.invalidate(arena_);
        cb(k, arena_.mapped);
      }
      const auto& kn = seg_.p_.kernels[k];
      std::fprintf(stderr, "vulkan trace: kernel %u %-40s %-20s %8.3f ms wall, %8.3f ms device\n", k, kn.name.c_str(),
                   plan::kernel_kind_name(kn.kind), double(rt::now_ns() - a) * 1e-6, prog->total_ms());
    }
  } else {
    program_->run();
  }
  const int64_t t2 = rt::now_ns();
  const uint8_t* down = arena_.mapped ? arena_.mapped : down_.mapped;
  if (arena_.mapped) A.invalidate(arena_); else A.invalidate(down_);
  for (const Xfer& x : downs_) std::memcpy(args.binding_ptrs[x.binding], down + (arena_.mapped ? x.arena_off : x.stage_off), x.bytes);
  const int64_t t3 = rt::now_ns();
  if (!args.profile) return;
  rt::RunProfile& pr = *args.profile;
  pr.upload_ns += t1 - t0;
  pr.download_ns += t3 - t2;
  const auto ms = program_ ? program_->step_ms() : std::vector<double>{};
  const int64_t base = t1 - pr.run_start_ns;
  int64_t at = base;
  for (uint32_t k = seg_.first_; k < seg_.last_; ++k) pr.kernels[k] = {at, at, args.backend_id};
  for (size_t i = 0; i < ms.size(); ++i) {
    const int64_t d = int64_t(ms[i] * 1e6);
    if (step_kernel_[i] < 0) {  // staging copies count as transfers
      (i == 0 || step_kernel_[i - 1] < 0 ? pr.upload_ns : pr.download_ns) += d;
    } else {
      auto& r = pr.kernels[size_t(step_kernel_[i])];
      if (r.end_ns == r.start_ns) r.start_ns = at;
      r.end_ns = at + d;
    }
    at += d;
  }
  if (ms.empty()) {  // no timestamps: the whole segment as one span on its first kernel
    pr.kernels[seg_.first_] = {base, t2 - pr.run_start_ns, args.backend_id};
  }
}

class VulkanBackend final : public rt::Backend {
 public:
  const char* name() const override { return "vulkan"; }
  rt::Availability availability(const rt::BackendOptions& o) const override {
    rt::Availability a;
    try {
      auto d = shared_device(o.vulkan);
      a.available = true;
      a.device = fmt::format("{} ({}, Vulkan {}.{})", d->caps().name, device_type_name(d->caps().type),
                             VK_API_VERSION_MAJOR(d->caps().api_version), VK_API_VERSION_MINOR(d->caps().api_version));
    } catch (const Error& e) {
      a.reason = e.message();
    }
    return a;
  }
  bool supports(const plan::Plan& p, uint32_t k, const rt::BackendOptions& opts, std::string* why) const override {
    std::shared_ptr<Device> d;
    try {
      d = shared_device(opts.vulkan);
    } catch (const Error& e) {
      if (why) *why = e.message();
      return false;
    }
    const std::string r = unsupported_reason(p, k, *d, opts.vulkan);
    if (why) *why = r;
    return r.empty();
  }
  std::unique_ptr<rt::PreparedSegment> prepare(const plan::Plan& p, uint32_t first, uint32_t last, const rt::SegmentIo& io,
                                               const rt::BackendOptions& opts) const override {
    return std::make_unique<VulkanSegment>(p, first, last, io, opts);
  }
};

}  // namespace
}  // namespace vilrt::vk

namespace vilrt::rt {
std::unique_ptr<Backend> make_vulkan_backend() { return std::make_unique<vk::VulkanBackend>(); }
}  // namespace vilrt::rt
