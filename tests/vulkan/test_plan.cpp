// Plan execution through the runtime core: LiteViLNet (96x320) compiled for Vulkan (FP32 plain and
// NC4HW4, FP16 with FP32 islands) run by Engine(backend "vulkan") against the reference executor on
// the source graph; per-kernel CPU fallback; device validation stays clean.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "harness.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "litevilnet_fixture.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/kernels.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/vulkan/backend.h"

namespace vilrt::vktest {
namespace {

// The shared LiteViLNet case (tests/common/litevilnet_fixture.h).
const ir::Graph& net() { return fixtures::litevilnet_96x320(); }
const std::map<std::string, Tensor>& inputs() { return fixtures::litevilnet_inputs(); }
const Tensor& reference() { return fixtures::litevilnet_reference_logits(); }

// The suite's engine options: validation layer required (messages counted by the device's debug
// messenger), no pipeline-cache file.
rt::VulkanOptions suite_options() {
  rt::VulkanOptions v;
  v.validation = true;
  v.require_validation = true;
  v.pipeline_cache_dir = "-";
  return v;
}

struct Result {
  double rel = 0, max_abs = 0, same_decision = 0;
  std::string describe;
};

Result run_plan(bool fp16, compiler::LayoutPolicy layout, std::vector<plan::KernelKind> cpu_kinds = {},
                rt::FallbackPolicy fb = rt::FallbackPolicy::AllowCpu) {
  compiler::CompileOptions co;
  co.fp16 = fp16;
  co.layout = layout;
  co.backend = plan::Backend::Vulkan;
  auto plan = compiler::compile(net(), co).plan;
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 2;
  eo.fallback = fb;
  eo.log_config = false;
  eo.vulkan = suite_options();
  eo.vulkan.cpu_kinds = std::move(cpu_kinds);
  auto engine = rt::Engine::create(std::move(plan), eo);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : inputs()) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  ctx->run();  // resubmission of the recorded command buffer gives the same result
  const auto y = ctx->output("logits");
  const Tensor& r = reference();
  Result res;
  double m = 1e-30;
  size_t same = 0;
  for (size_t i = 0; i < r.data.size(); ++i) {
    res.max_abs = std::max(res.max_abs, double(std::fabs(y[i] - r.data[i])));
    m = std::max(m, double(std::fabs(r.data[i])));
    same += (y[i] > 0.f) == (r.data[i] > 0.f);  // sigmoid(x) >= 0.5  <=>  x >= 0
  }
  res.rel = res.max_abs / m;
  res.same_decision = double(same) / double(r.data.size());
  res.describe = engine->describe();
  const auto& kb = engine->kernel_backend();
  size_t on_cpu = 0;
  for (auto b : kb) on_cpu += b != 0;
  res.describe += fmt::format(" [{} kernels on cpu]", on_cpu);
  return res;
}

void expect_backend_clean() {
  auto dev = vk::shared_device(suite_options());
  const auto v = dev->validation();
  EXPECT_EQ(v.errors + v.warnings, 0u);
  for (const auto& m : v.messages) ADD_FAILURE() << m;
}

TEST(VulkanPlan, LiteViLNetFp32Plain) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const Result r = run_plan(false, compiler::LayoutPolicy::Plain);
  EXPECT_LT(r.rel, 1e-4) << r.describe;
  expect_backend_clean();
}

TEST(VulkanPlan, LiteViLNetFp32Packed) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const Result r = run_plan(false, compiler::LayoutPolicy::Auto);
  EXPECT_LT(r.rel, 1e-4) << r.describe;
  expect_backend_clean();
}

TEST(VulkanPlan, LiteViLNetFp16WithFp32Islands) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  if (!vk::shared_device(suite_options())->caps().fp16_storage) GTEST_SKIP() << "no 16-bit storage";
  const Result r = run_plan(true, compiler::LayoutPolicy::Auto);
  std::printf("fp16 plan vs fp32 reference: max abs logit error %.4g, normwise %.4g, same decision %.5f%%\n", r.max_abs, r.rel,
              100 * r.same_decision);
  EXPECT_GE(r.same_decision, 0.999) << r.describe;
  EXPECT_LT(r.rel, 2e-2) << r.describe;
  expect_backend_clean();
}

TEST(VulkanPlan, PerKernelCpuFallback) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const Result r = run_plan(false, compiler::LayoutPolicy::Auto,
                            {plan::KernelKind::Resize, plan::KernelKind::GlobalQueryAttention, plan::KernelKind::Eca});
  EXPECT_LT(r.rel, 1e-4) << r.describe;
  EXPECT_NE(r.describe.find("cpu fallback"), std::string::npos) << r.describe;
  expect_backend_clean();
}

TEST(VulkanPlan, StrictRefusesFallback) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  try {
    run_plan(false, compiler::LayoutPolicy::Auto, {plan::KernelKind::Resize}, rt::FallbackPolicy::Strict);
    FAIL() << "Strict must refuse a plan with CPU kernels";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::Unsupported);
    EXPECT_NE(e.message().find("forced onto the CPU"), std::string::npos) << e.message();
  }
}

// Debugging aid (run with --gtest_also_run_disabled_tests): executes the packed FP32 plan kernel by
// kernel on the device and on the reference kernels over a host arena, reporting the first kernel
// whose output differs.
TEST(VulkanPlan, DISABLED_FirstDivergingKernel) {
  compiler::CompileOptions co;
  co.backend = plan::Backend::Vulkan;
  auto p = compiler::compile(net(), co).plan;
  std::vector<uint8_t> host(p.memory.arena_bytes, 0);
  for (const auto& in : p.inputs) plan_exec::write_binding(p.bindings[in.binding], inputs().at(in.name), host.data());
  std::vector<Tensor> w;
  for (uint32_t i = 0; i < p.weight_refs.size(); ++i) w.push_back(p.weight(i));
  bool reported = false;
  rt::VulkanOptions cfg = suite_options();
  cfg.trace = true;
  cfg.on_kernel = [&](uint32_t k, const uint8_t* dev) {
    const auto& kn = p.kernels[k];
    std::vector<Tensor> owned;
    owned.reserve(kn.operands.size());
    std::vector<const Tensor*> ins;
    for (const auto& o : kn.operands) {
      if (o.type == plan::Operand::Type::None) { ins.push_back(nullptr); continue; }
      if (o.type == plan::Operand::Type::Weight) { ins.push_back(&w[o.index]); continue; }
      owned.push_back(plan_exec::read_binding(p.bindings[o.index], host.data()));
      ins.push_back(&owned.back());
    }
    const auto& info = plan::kernel_kind_info(kn.kind);
    const auto& ob = p.bindings[kn.outputs[0]];
    Tensor y;
    if (!info.op) { y = *ins[0]; y.shape = ob.shape; }
    else { ir::Node n; n.name = kn.name; n.op = *info.op; n.attrs = kn.attrs; y = ref::run_node(n, ins).at(0); }
    plan_exec::write_binding(ob, y, host.data());
    const Tensor got = plan_exec::read_binding(ob, dev);
    const double e = rel_error(got, y);
    if (e > 1e-4 && !reported) {
      reported = true;
      ADD_FAILURE() << "kernel " << k << " '" << kn.name << "' (" << info.name << ") differs: " << e << " got[0..3] " << got.data[0]
                    << " " << got.data[1] << " " << got.data[2] << " ref " << y.data[0] << " " << y.data[1] << " " << y.data[2]
                    << " in(dev) " << plan_exec::read_binding(p.bindings[kn.operands[0].index], dev).data[0];
    }
  };
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.log_config = false;
  eo.vulkan = cfg;
  auto engine = rt::Engine::create(p, eo);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : inputs()) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
}

}  // namespace
}  // namespace vilrt::vktest
