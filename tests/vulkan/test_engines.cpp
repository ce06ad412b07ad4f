// Per-engine Vulkan configuration on LiteViLNet 96x320: validation enabled through the engine's
// options stays at zero messages (counted by the device's debug messenger) with the pipeline cache
// on disk in every state it can be in (cold file, seeded from the file, merged into a cache that
// already made pipelines); two engines on one device, one after the other and at the same time; a
// probe instance created and destroyed while an engine is alive; prepare figures per engine.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include <fmt/format.h>
#include <unistd.h>

#include "harness.h"
#include "litevilnet_fixture.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/vulkan/backend.h"

namespace vilrt::vktest {
namespace {

const plan::Plan& lv_plan() {
  static const plan::Plan p = [] {
    compiler::CompileOptions co;
    co.backend = plan::Backend::Vulkan;
    return compiler::compile(fixtures::litevilnet_96x320(), co).plan;
  }();
  return p;
}

rt::VulkanOptions validated(const std::filesystem::path& cache_dir = "-") {
  rt::VulkanOptions v;
  v.validation = true;
  v.require_validation = true;
  v.pipeline_cache_dir = cache_dir;
  return v;
}

std::shared_ptr<const rt::Engine> make_engine(const rt::VulkanOptions& v) {
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 2;
  eo.fallback = rt::FallbackPolicy::Strict;  // every kernel on the device
  eo.log_config = false;
  eo.vulkan = v;
  return rt::Engine::create(lv_plan(), eo);
}

// Normwise error of one run of `ctx` against the reference logits.
double run_error(rt::ExecutionContext& ctx) {
  for (const auto& [name, t] : fixtures::litevilnet_inputs()) ctx.set_input(name, rt::ConstTensorView(t));
  ctx.run();
  const auto y = ctx.output("logits");
  const Tensor& r = fixtures::litevilnet_reference_logits();
  double m = 1e-30, e = 0;
  for (size_t i = 0; i < r.data.size(); ++i) {
    e = std::max(e, double(std::fabs(y[i] - r.data[i])));
    m = std::max(m, double(std::fabs(r.data[i])));
  }
  return e / m;
}

void expect_clean(const rt::VulkanOptions& v, const char* what) {
  const auto s = vk::shared_device(v)->validation();
  EXPECT_EQ(s.errors, 0u) << what;
  EXPECT_EQ(s.warnings, 0u) << what;
  for (const auto& m : s.messages) ADD_FAILURE() << what << ": " << m;
}

std::filesystem::path fresh_dir(const char* name) {
  const auto d = std::filesystem::temp_directory_path() / fmt::format("vilrt_test_{}_{}", name, ::getpid());
  std::filesystem::remove_all(d);
  return d;
}

TEST(VulkanEngines, ValidationThroughOptionsIsCleanWithThePipelineCacheInEveryState) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const auto dir = fresh_dir("pcache");
  // Devices of their own (descriptor_sets differs from the other suites' devices).
  // Device 1: a cold cache file, written after its pipelines were made.
  rt::VulkanOptions cold = validated(dir);
  cold.descriptor_sets = 4001;
  {
    auto e = make_engine(cold);
    ASSERT_EQ(e->prepare_stats().size(), 1u);
    const rt::PrepareStats& st = e->prepare_stats()[0];
    EXPECT_EQ(st.backend, "vulkan");
    EXPECT_EQ(st.first, 0u);
    EXPECT_EQ(st.last, uint32_t(lv_plan().kernels.size()));
    EXPECT_EQ(st.pipeline_cache, "miss");
    EXPECT_GT(st.pipelines, 0u);
    EXPECT_GT(st.seconds, 0.0);
    EXPECT_TRUE(std::filesystem::exists(st.cache_file)) << st.cache_file;
    EXPECT_NE(e->describe().find("validation layer on"), std::string::npos) << e->describe();
    EXPECT_LT(run_error(*e->create_context()), 1e-4);
  }
  expect_clean(cold, "cold pipeline cache");
  // Device 2: pipelines made without a cache file, then the file opened: merged into the cache whose
  // handle the device's pipeline library already used (it must stay valid).
  rt::VulkanOptions merged = validated("-");
  merged.descriptor_sets = 4002;
  {
    auto a = make_engine(merged);
    EXPECT_EQ(a->prepare_stats().at(0).pipeline_cache, "disabled");
    merged.pipeline_cache_dir = dir;
    auto b = make_engine(merged);
    EXPECT_EQ(b->prepare_stats().at(0).pipeline_cache, "hit");
    EXPECT_LT(run_error(*b->create_context()), 1e-4);
  }
  expect_clean(merged, "pipeline cache merged after pipelines were made");
  std::filesystem::remove_all(dir);
}

TEST(VulkanEngines, TwoEnginesShareOneDeviceInTurnAndAtTheSameTime) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const rt::VulkanOptions v = validated();
  auto a = make_engine(v);
  auto b = make_engine(v);
  auto ca = a->create_context(), cb = b->create_context();
  EXPECT_LT(run_error(*ca), 1e-4);
  EXPECT_LT(run_error(*cb), 1e-4);
  double ea = 1, eb = 1;
  std::thread t([&] { ea = run_error(*ca); });
  eb = run_error(*cb);
  t.join();
  EXPECT_LT(ea, 1e-4);
  EXPECT_LT(eb, 1e-4);
  ca.reset();
  a.reset();  // the other engine keeps the device
  EXPECT_LT(run_error(*cb), 1e-4);
  expect_clean(v, "two engines on one device");
}

TEST(VulkanEngines, ProbeInstanceWhileAnEngineIsAlive) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const rt::VulkanOptions v = validated();
  auto e = make_engine(v);
  auto c = e->create_context();
  EXPECT_LT(run_error(*c), 1e-4);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(vk::list_devices().empty());  // probe instances, created and destroyed
  {
    vk::DeviceOptions o;  // another instance and device, without validation, destroyed while the engine lives
    auto other = vk::Device::create(o);
    EXPECT_FALSE(other->validation_enabled());
  }
  EXPECT_LT(run_error(*c), 1e-4);
  auto c2 = e->create_context();  // new device objects after the probes
  EXPECT_LT(run_error(*c2), 1e-4);
  expect_clean(v, "probe instance while an engine is alive");
}

}  // namespace
}  // namespace vilrt::vktest
