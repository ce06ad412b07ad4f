// Vulkan device faults a robot meets: a device-memory allocation that fails (out of memory) and a
// queue submission that fails (a lost device), injected through VulkanOptions::fail_allocation_after
// / fail_submit_after (test-only fields of the options struct). Each must end in a vilrt::Error of
// category Device naming the allocation (bytes, memory type, heap) or the submission, nothing may
// hang, and the same device (after an allocation failure) or a rebuilt engine (after a lost device)
// must give outputs bit-identical to a clean run. Also: a memory budget below the plan's arena is
// refused before any device allocation, naming the limit.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>

#include "small_plan.h"
#include "vilrt/error.h"

namespace vilrt {
namespace {

rt::EngineOptions vk_options() {
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 1;
  eo.fallback = rt::FallbackPolicy::Strict;
  // one pipeline cache for the whole test: every new device starts from it (no recompiles)
  static const struct Dir {
    std::filesystem::path p = std::filesystem::temp_directory_path() / ("vilrt_device_faults_" + std::to_string(::getpid()));
    ~Dir() { std::error_code ec; std::filesystem::remove_all(p, ec); }
  } cache;
  eo.vulkan.pipeline_cache_dir = cache.p;
  eo.log_config = false;
  return eo;
}

// A clean Vulkan engine's logits, or empty without a Vulkan device.
std::vector<float> clean_logits() {
  try {
    return reltest::run_once(*rt::Engine::create(reltest::small_plan(), vk_options()));
  } catch (const Error& e) {
    if (e.category() == ErrorCategory::Device) return {};
    throw;
  }
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

bool has(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

TEST(DeviceFaults, FailedAllocationIsReportedAndTheDeviceStaysUsable) {
  const auto want = clean_logits();
  if (want.empty()) GTEST_SKIP() << "no Vulkan device";
  int failures = 0;
  bool ran = false;
  // Allocation N of a fresh device fails (each N its own device: the injection is part of the
  // device's options); walk N up until engine + context + run need fewer allocations than N.
  for (int64_t n = 0; n < 64 && !ran; ++n) {
    auto eo = vk_options();
    eo.vulkan.fail_allocation_after = n;
    std::vector<float> got;
    try {
      got = reltest::run_once(*rt::Engine::create(reltest::small_plan(), eo));
      ran = true;
      EXPECT_TRUE(same_bits(got, want)) << "allocation " << n << " was never made, yet the outputs differ";
      break;
    } catch (const Error& e) {
      ++failures;
      const std::string m = e.what();
      EXPECT_EQ(e.category(), ErrorCategory::Device) << m;
      EXPECT_TRUE(has(m, "vkAllocateMemory of ") && has(m, " bytes") && has(m, "heap ") && has(m, "memory type ") &&
                  has(m, "VK_ERROR_OUT_OF_DEVICE_MEMORY") && has(m, ("allocation " + std::to_string(n)).c_str()))
          << m;
    }
    // The failure was one-shot: the same device (same options) serves a new engine, bit-identical.
    EXPECT_TRUE(same_bits(reltest::run_once(*rt::Engine::create(reltest::small_plan(), eo)), want))
        << "after failed allocation " << n;
  }
  EXPECT_TRUE(ran) << "engine + context + run still failing at allocation 64";
  // (lavapipe: one 64 MiB block holds this plan's weights and arena, so one allocation)
  EXPECT_GE(failures, 1);
}

TEST(DeviceFaults, FailedSubmissionLosesTheDeviceWithoutAHangAndARebuiltEngineWorks) {
  const auto want = clean_logits();
  if (want.empty()) GTEST_SKIP() << "no Vulkan device";
  int failures = 0;
  bool ran = false;
  for (int64_t n = 0; n < 32 && !ran; ++n) {
    auto eo = vk_options();
    eo.vulkan.fail_submit_after = n;
    std::shared_ptr<const rt::Engine> e;
    std::unique_ptr<rt::ExecutionContext> ctx;
    std::vector<Tensor> in;  // outlives ctx's input views (the second run below)
    try {
      e = rt::Engine::create(reltest::small_plan(), eo);
      in = reltest::small_inputs(*e);
      ctx = e->create_context();
      for (size_t i = 0; i < in.size(); ++i) ctx->set_input(e->inputs()[i].name, rt::ConstTensorView(in[i]));
      ctx->run();
      const auto o = ctx->output("logits");
      ran = true;
      EXPECT_TRUE(same_bits({o.begin(), o.end()}, want)) << "submission " << n << " was never made, yet the outputs differ";
      break;
    } catch (const Error& err) {
      ++failures;
      const std::string m = err.what();
      EXPECT_EQ(err.category(), ErrorCategory::Device) << m;
      EXPECT_TRUE(has(m, "vkQueueSubmit") && has(m, ("submission " + std::to_string(n)).c_str()) && has(m, "VK_ERROR_DEVICE_LOST") &&
                  has(m, "lost"))
          << m;
    }
    // The device is lost: a second run of the same context fails at once (no hang, no crash).
    if (ctx) {
      try {
        ctx->run();
        ADD_FAILURE() << "a run on a lost device succeeded (submission " << n << ")";
      } catch (const Error& err) {
        EXPECT_EQ(err.category(), ErrorCategory::Device);
        EXPECT_TRUE(has(err.what(), "lost")) << err.what();
      }
    }
    ctx.reset();
    e.reset();
    // The rebuilt engine (a clean device) gives the clean outputs.
    EXPECT_TRUE(same_bits(clean_logits(), want)) << "after failed submission " << n;
  }
  EXPECT_TRUE(ran) << "engine + context + run still failing at submission 32";
  EXPECT_GE(failures, 1);
}

TEST(DeviceFaults, BudgetBelowTheArenaIsRefusedBeforeAnyDeviceAllocation) {
  if (clean_logits().empty()) GTEST_SKIP() << "no Vulkan device";
  auto eo = vk_options();
  eo.max_memory_bytes = reltest::small_plan().memory.arena_bytes - 1;
  // Were anything allocated on the device first, the injected failure of allocation 0 would be
  // the error instead of the budget's.
  eo.vulkan.fail_allocation_after = 0;
  eo.vulkan.descriptor_sets = 4096 + 77;  // a device of its own (not the first test's, whose allocation 0 is spent)
  try {
    (void)rt::Engine::create(reltest::small_plan(), eo);
    FAIL() << "a plan over the memory budget was accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_EQ(e.category(), ErrorCategory::InvalidArgument) << m;
    EXPECT_TRUE(has(m, ("max_memory_bytes = " + std::to_string(eo.max_memory_bytes) + " bytes").c_str())) << m;
    EXPECT_FALSE(has(m, "vkAllocateMemory")) << m;
  }
  // the same options with the budget restored run (and meet the injected failure only now)
  eo.max_memory_bytes = rt::EngineOptions{}.max_memory_bytes;
  try {
    (void)reltest::run_once(*rt::Engine::create(reltest::small_plan(), eo));
    ADD_FAILURE() << "the injected failure of allocation 0 never happened";
  } catch (const Error& e) {
    EXPECT_TRUE(has(e.what(), "vkAllocateMemory") && has(e.what(), "allocation 0")) << e.what();
  }
}

}  // namespace
}  // namespace vilrt
