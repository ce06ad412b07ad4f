// Device layer: selection, capability record, allocator, pipeline cache persistence, absence of a
// loader / of devices (simulated in a forked child), validation messages counted.
#include <cstdlib>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <unistd.h>

#include <gtest/gtest.h>

#include "harness.h"
#include "vilrt/error.h"
#include "vilrt/plan/plan.h"
#include "vilrt/vulkan/device.h"

namespace vilrt::vktest {
namespace {

TEST(VulkanDevice, ProbesCapabilities) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  const auto& c = dev->caps();
  EXPECT_FALSE(c.name.empty());
  EXPECT_GE(c.max_workgroup_invocations, 128u);
  EXPECT_GE(c.max_storage_buffer_range, 1u << 27);
  EXPECT_GT(c.subgroup_size, 0u);
  EXPECT_TRUE(dev->validation_enabled());
  const std::string d = c.describe();
  EXPECT_NE(d.find("fp16 storage"), std::string::npos);
  plan::DeviceFeatures want;
  want.fp16_storage = true;
  want.subgroup_size = 1024;  // no device has that
  const auto missing = c.missing(want);
  EXPECT_FALSE(missing.empty());
  EXPECT_NE(missing.back().find("subgroup size 1024"), std::string::npos);
}

TEST(VulkanDevice, SelectsByIndexAndName) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  const auto list = vk::list_devices();
  ASSERT_FALSE(list.empty());
  vk::DeviceOptions o;
  o.index = 0;
  EXPECT_EQ(vk::Device::create(o)->caps().name, list[0].name);
  o.index = int(list.size());
  try {
    vk::Device::create(o);
    FAIL() << "an out-of-range --device must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::Device);
    EXPECT_NE(e.message().find("only"), std::string::npos) << e.message();
  }
  o.index = -1;
  o.name = "no-such-device-xyz";
  try {
    vk::Device::create(o);
    FAIL() << "an impossible name filter must throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::Device);
    EXPECT_NE(e.message().find("no-such-device-xyz"), std::string::npos) << e.message();
  }
}

TEST(VulkanDevice, NoLoaderIsAClearError) {
  vk::DeviceOptions o;
  o.loader_library = "libvulkan-that-does-not-exist.so.9";
  try {
    vk::Device::create(o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::Device);
    EXPECT_NE(e.message().find("no Vulkan loader"), std::string::npos) << e.message();
  }
}

TEST(VulkanDeviceDeathTest, NoDriverIsAClearError) {
  // Only this test touches the environment, in a forked child: an ICD list pointing at nothing.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("VK_ICD_FILENAMES", "/nonexistent/icd.json", 1);
        setenv("VK_DRIVER_FILES", "/nonexistent/icd.json", 1);
        try {
          vk::Device::create({});
        } catch (const Error& e) {
          std::fprintf(stderr, "%s\n", e.what());
          std::exit(e.category() == ErrorCategory::Device ? 3 : 4);
        }
        std::exit(5);
      },
      ::testing::ExitedWithCode(3), "no Vulkan (device|driver)");
}

// Each device calls through its own tables: with the validation layer on one instance only, that
// device's functions are the layer's and the other's are not; destroying one leaves the other working.
TEST(VulkanDevice, DispatchTablesBelongToTheirDevice) {
  auto validated = device();
  if (!validated) GTEST_SKIP() << "no Vulkan device";
  std::shared_ptr<vk::Device> plain = vk::Device::create(vk::DeviceOptions{});
  ASSERT_FALSE(plain->validation_enabled());
  EXPECT_NE(plain->instance(), validated->instance());
  EXPECT_NE(plain->fn().vkCreateComputePipelines, nullptr);
  if (!std::getenv("VK_INSTANCE_LAYERS")) {  // (layers forced on every instance make both the layer's)
    EXPECT_NE(plain->fn().vkCreateComputePipelines, validated->fn().vkCreateComputePipelines);
    EXPECT_NE(plain->fn().vkQueueSubmit, validated->fn().vkQueueSubmit);
  }
  plain.reset();  // its instance is gone; the validated device still allocates and maps memory
  auto& A = validated->allocator();
  vk::Allocation a = A.allocate(4096, vk::MemoryUsage::Upload);
  ASSERT_TRUE(a);
  ASSERT_NE(a.mapped, nullptr);
  std::memset(a.mapped, 1, 4096);
  A.flush(a);
  A.release(a);
  expect_validation_clean();
}

TEST(VulkanAllocator, SubAllocatesAndCoalesces) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  auto& al = dev->allocator();
  auto a = al.allocate(1000, vk::MemoryUsage::Device);
  auto b = al.allocate(5000, vk::MemoryUsage::Device);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a.buffer, b.buffer);  // one block
  EXPECT_GE(b.offset, a.offset + 1000);
  EXPECT_EQ(a.offset % dev->caps().min_storage_offset_alignment, 0u);
  const auto before = al.bytes_reserved();
  al.release(a);
  al.release(b);
  auto c = al.allocate(6000, vk::MemoryUsage::Device);
  EXPECT_EQ(al.bytes_reserved(), before);  // reused, no new block
  al.release(c);
  auto up = al.allocate(64, vk::MemoryUsage::Upload);
  EXPECT_NE(up.mapped, nullptr);
  al.release(up);
}

TEST(VulkanPipelineCache, PersistsAndRejectsForeignData) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  const auto dir = std::filesystem::temp_directory_path() / ("vilrt-vkpc-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  {
    vk::PipelineCache pc(dev->fn(), dev->handle(), dev->caps());
    EXPECT_EQ(pc.open(dir, 0x1234), vk::CacheState::Miss);
    std::string why;
    EXPECT_TRUE(pc.save(&why)) << why;
    EXPECT_TRUE(std::filesystem::exists(pc.file()));
  }
  {
    vk::PipelineCache pc(dev->fn(), dev->handle(), dev->caps());
    EXPECT_EQ(pc.open(dir, 0x1234), vk::CacheState::Hit);
  }
  {
    vk::PipelineCache pc(dev->fn(), dev->handle(), dev->caps());
    EXPECT_EQ(pc.open(dir, 0x9999), vk::CacheState::Miss);  // other plan hash: another file
  }
  // damage the file: garbage and a foreign header are misses, never a crash
  vk::PipelineCache probe(dev->fn(), dev->handle(), dev->caps());
  probe.open(dir, 0x1234);
  const auto f = probe.file();
  {
    std::ofstream out(f, std::ios::binary | std::ios::trunc);
    out << "garbage";
  }
  {
    vk::PipelineCache pc(dev->fn(), dev->handle(), dev->caps());
    std::string why;
    EXPECT_EQ(pc.open(dir, 0x1234, &why), vk::CacheState::Rejected);
    EXPECT_NE(why.find("shorter"), std::string::npos) << why;
  }
  {
    std::vector<uint8_t> hdr(64, 0);
    const uint32_t w[4] = {32, 1, dev->caps().vendor_id + 1, dev->caps().device_id};
    std::memcpy(hdr.data(), w, 16);
    std::ofstream out(f, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(hdr.data()), std::streamsize(hdr.size()));
  }
  {
    vk::PipelineCache pc(dev->fn(), dev->handle(), dev->caps());
    std::string why;
    EXPECT_EQ(pc.open(dir, 0x1234, &why), vk::CacheState::Rejected);
    EXPECT_NE(why.find("vendor"), std::string::npos) << why;
  }
  std::filesystem::remove_all(dir);
  expect_validation_clean();
}

}  // namespace
}  // namespace vilrt::vktest
