// The conformance table (case_table.h) on the Vulkan backend, through the real compiler and the
// runtime engine: every case in each precision variant the device has (FP32, FP16 storage, FP16
// arithmetic) and in each layout (plain NCHW with texel buffers on; NC4HW4 with texel buffers on
// and off), with the validation layer on and zero validation messages as a pass criterion. Each run
// asserts what ran: every kernel on the device (a kernel the engine sends to the CPU fails unless
// the case lists that fallback), in the variant the plan asks for, on a texel family exactly when
// NC4HW4 with texels on (for the cases that have one). Skipped, visibly, only without a device.
// VILRT_CONFORMANCE_SLOW=1 builds the slow part (the large cases marked slow) instead of the fast one.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include <fmt/format.h>

#include "harness.h"
#include "vilrt/error.h"
#include "vilrt/vulkan/backend.h"
#include "vilrt/vulkan/kernels.h"

#ifndef VILRT_CONFORMANCE_SLOW
#define VILRT_CONFORMANCE_SLOW 0
#endif

namespace vilrt::conformance {
namespace {

rt::VulkanOptions vk_options(bool texels) {
  rt::VulkanOptions o;
  o.validation = true;
  o.require_validation = true;
  o.texel_buffers = texels;
  o.pipeline_cache_dir = "-";
  return o;
}

// The device of the runs (validation on), or nullptr (with the reason) when there is none.
std::shared_ptr<vk::Device> device(bool texels, std::string* why = nullptr) {
  try {
    return vk::shared_device(vk_options(texels));
  } catch (const Error& e) {
    if (why) *why = e.what();
    return nullptr;
  }
}

bool texel_family(const std::string& f) { return f == "conv4" || f == "dw4" || f == "pool4" || f == "scale4"; }

void expect_validation_clean(const vk::Device& dev, const std::string& what) {
  const auto v = dev.validation();
  EXPECT_EQ(v.errors, 0u) << what;
  EXPECT_EQ(v.warnings, 0u) << what;
  for (const auto& m : v.messages) ADD_FAILURE() << what << ": " << m;
}

void run_config(const Case& cs, const Built& b, const Tensor& want, const Config& c) {
  auto dev = device(c.texels);
  ASSERT_TRUE(dev);
  const std::string what = cs.name + " on " + c.str();
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.fallback = rt::FallbackPolicy::AllowCpu;  // a fallback is reported below, naming the kernel
  eo.threads = cpu_threads();
  eo.vulkan = vk_options(c.texels);
  eo.log_config = false;
  auto engine = rt::Engine::create(compile_case(b, c), eo);
  ASSERT_EQ(engine->primary_backend(), "vulkan") << what << ": " << engine->fallback_note();
  const plan::Plan& pl = engine->plan();
  // Kernels the engine sent to the CPU: each must be an expected fallback.
  std::vector<bool> seen(cs.fallbacks.size(), false);
  for (const auto& f : engine->fallback_kernels()) {
    bool expected = false;
    for (size_t i = 0; i < seen.size(); ++i) {
      const auto& ef = cs.fallbacks[i];
      if (ef.target == Target::Vulkan && ef.when(c) && f.reason.find(ef.reason) != std::string::npos) expected = seen[i] = true;
    }
    EXPECT_TRUE(expected) << what << ": kernel " << f.index << " '" << f.name << "' (" << plan::kernel_kind_name(f.kind)
                          << ") ran on the CPU fallback: " << f.reason;
  }
  for (size_t i = 0; i < seen.size(); ++i)
    if (cs.fallbacks[i].target == Target::Vulkan && cs.fallbacks[i].when(c))
      EXPECT_TRUE(seen[i]) << what << ": expected a CPU fallback (" << cs.fallbacks[i].reason << ") that did not happen";
  // What the device runs for the kernels it kept: variant and families.
  bool any_texel = false;
  for (uint32_t k = 0; k < pl.kernels.size(); ++k) {
    if (engine->kernel_backend()[k] != 0) continue;
    const plan::Kernel& kn = pl.kernels[k];
    const auto impl = vk::kernel_impls(pl, k, k + 1, *dev).at(0);
    std::string fams;
    for (const auto& [f, p] : impl.dispatches) {
      fams += fmt::format(" {}.{}", f, shaders::to_string(p));
      any_texel |= texel_family(f);
      if (texel_family(f))
        EXPECT_TRUE(c.texels && c.layout == compiler::LayoutPolicy::Packed) << what << ": kernel " << k << " ran texel family " << f;
    }
    const bool f32_out = pl.bindings.at(kn.outputs.at(0)).dtype == plan::DType::F32;
    const shaders::Precision want_p = c.regime == Regime::Fp32 || f32_out ? shaders::Precision::F32
                                      : c.regime == Regime::Fp16Arith && dev->caps().fp16_arithmetic ? shaders::Precision::F16Arith
                                                                                                       : shaders::Precision::F16Storage;
    EXPECT_EQ(impl.precision, want_p) << what << ": kernel " << k << " '" << kn.name << "' (" << plan::kernel_kind_name(kn.kind)
                                      << ") runs variant " << shaders::to_string(impl.precision) << ";" << fams;
    if (c.regime != Regime::Fp32 && !kn.fp32_reason.empty()) EXPECT_TRUE(f32_out) << what << ": FP32 island " << kn.name;
  }
  if (cs.texel && c.texels && c.layout == compiler::LayoutPolicy::Packed && dev->caps().texel_f32)
    EXPECT_TRUE(any_texel) << what << ": no texel family ran";
  expect_close(run_engine(*engine, b), want, c.regime, what + "; " + engine->describe());
  expect_validation_clean(*dev, what);
}

void check_vulkan(const Case& cs) {
  std::string why;
  auto dev = device(true, &why);
  if (!dev) GTEST_SKIP() << "no Vulkan device (with the validation layer) on this machine: " << why;
  const Built b = cs.build();
  const Tensor want = truth(b);
  const auto& caps = dev->caps();
  for (Regime r : {Regime::Fp32, Regime::Fp16Storage, Regime::Fp16Arith}) {
    if (r != Regime::Fp32 && !caps.fp16_storage) {
      std::printf("[ NOTE ] %s: the device lacks 16-bit storage; %s not run\n", cs.name.c_str(), regime_name(r));
      continue;
    }
    if (r == Regime::Fp16Arith && !caps.fp16_arithmetic) {
      std::printf("[ NOTE ] %s: the device lacks FP16 arithmetic; fp16arith not run\n", cs.name.c_str());
      continue;
    }
    run_config(cs, b, want, {Target::Vulkan, r, rt::CpuIsa::Auto, compiler::LayoutPolicy::Plain, true});
    run_config(cs, b, want, {Target::Vulkan, r, rt::CpuIsa::Auto, compiler::LayoutPolicy::Packed, true});
    if (caps.texel_f32) run_config(cs, b, want, {Target::Vulkan, r, rt::CpuIsa::Auto, compiler::LayoutPolicy::Packed, false});
  }
}

std::vector<size_t> selected() {
  std::vector<size_t> v;
  for (size_t i = 0; i < cases().size(); ++i)
    if (cases()[i].vulkan && cases()[i].slow == bool(VILRT_CONFORMANCE_SLOW)) v.push_back(i);
  return v;
}

class ConformanceVulkan : public ::testing::TestWithParam<size_t> {};

TEST_P(ConformanceVulkan, MatchesReference) { check_vulkan(cases()[GetParam()]); }

INSTANTIATE_TEST_SUITE_P(All, ConformanceVulkan, ::testing::ValuesIn(selected()),
                         [](const ::testing::TestParamInfo<size_t>& i) { return cases()[i.param].name; });

#if !VILRT_CONFORMANCE_SLOW
// Every plan kernel kind (the op table's VILRT_KERNEL_KIND list) is produced by at least one case
// the Vulkan backend runs, or listed here as unsupported on it with the reason (none today).
TEST(ConformanceCompleteness, Vulkan) {
  const std::map<plan::KernelKind, std::string> unsupported = {};
  std::set<plan::KernelKind> seen;
  for (const auto& cs : cases()) {
    if (!cs.vulkan) continue;
    const Built b = cs.build();
    for (auto lay : {compiler::LayoutPolicy::Plain, compiler::LayoutPolicy::Packed})
      for (Regime r : {Regime::Fp32, Regime::Fp16Storage})
        for (const auto& k : compile_case(b, {Target::Vulkan, r, rt::CpuIsa::Auto, lay}).kernels) seen.insert(k.kind);
  }
  std::string missing;
  for (int k = 0; k < int(plan::KernelKind::kCount); ++k) {
    const auto kind = plan::KernelKind(k);
    if (!seen.count(kind) && !unsupported.count(kind)) missing += std::string(" ") + plan::kernel_kind_name(kind);
    // a kind with a shader must not hide in the unsupported list, nor one without it be left out
    if (unsupported.count(kind)) EXPECT_EQ(vk::kernel_row(kind), nullptr) << plan::kernel_kind_name(kind) << " has a shader";
    else EXPECT_NE(vk::kernel_row(kind), nullptr) << plan::kernel_kind_name(kind) << " has no Vulkan shader and is not listed";
  }
  EXPECT_TRUE(missing.empty()) << "kernel kinds no conformance case runs on vulkan:" << missing;
}
#endif

}  // namespace
}  // namespace vilrt::conformance
