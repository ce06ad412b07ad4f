// Plan kernels whose attributes have the wrong kind: the Vulkan backend refuses them with an
// InvalidModel error naming the kernel (index, kind, name), the attribute and the expected and
// actual kinds, instead of encoding a default (ir attribute accessors, kernels.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "harness.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::vktest {
namespace {

// x [1, 8, 6, 10] -> op `op` with attrs, compiled for the Vulkan backend (FP32).
plan::Plan one_op_plan(ir::OpType op, ir::Attrs attrs) {
  ir::Graph g;
  g.name = "attr_kinds";
  g.add_input("x", {1, 8, 6, 10});
  g.add_output(g.add_node(op, "act", {"x"}, std::move(attrs)));
  compiler::CompileOptions co;
  co.backend = plan::Backend::Vulkan;
  return compiler::compile(g, co).plan;
}

uint32_t kernel_of(const plan::Plan& p, plan::KernelKind kind) {
  for (uint32_t k = 0; k < p.kernels.size(); ++k)
    if (p.kernels[k].kind == kind) return k;
  ADD_FAILURE() << "no " << plan::kernel_kind_name(kind) << " kernel in the plan";
  return 0;
}

// Engine creation on "vulkan" must fail with InvalidModel and a message containing every `want` (plan::verify
// checks attribute kinds against the op table first; the encoders' typed lookups stand behind it).
void expect_refused(plan::Plan p, const std::vector<std::string>& want) {
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 1;
  eo.log_config = false;
  try {
    auto engine = rt::Engine::create(std::move(p), eo);
    FAIL() << "a kernel with a mistyped attribute was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::InvalidModel) << e.what();
    for (const auto& w : want) EXPECT_NE(e.message().find(w), std::string::npos) << "'" << w << "' missing in: " << e.message();
  }
}

TEST(VulkanPlanAttrs, FloatAttributeGivenAsIntIsRefused) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  plan::Plan p = one_op_plan(ir::OpType::HardSigmoid, {{"alpha", 0.25f}, {"beta", 0.5f}});
  const uint32_t k = kernel_of(p, plan::KernelKind::HardSigmoid);
  p.kernels[k].attrs["alpha"] = int64_t(1);  // was the float 0.25: formerly encoded as 1.0 without a word
  expect_refused(std::move(p), {"kernel " + std::to_string(k), "'act'", "HardSigmoid", "attribute 'alpha'", "has kind int",
                                "expected float"});
}

TEST(VulkanPlanAttrs, StringAttributeGivenAsFloatIsRefused) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  plan::Plan p = one_op_plan(ir::OpType::Gelu, {{"approximate", std::string("tanh")}});
  const uint32_t k = kernel_of(p, plan::KernelKind::Gelu);
  p.kernels[k].attrs["approximate"] = 1.f;  // formerly std::bad_variant_access out of the encoder
  expect_refused(std::move(p), {"kernel " + std::to_string(k), "'act'", "Gelu", "attribute 'approximate'", "has kind float",
                                "expected string"});
}

// The control: the same plan, well typed, runs on the device with the attribute values it carries
// (HardSigmoid's definition, max(0, min(1, alpha x + beta)), as the reference).
TEST(VulkanPlanAttrs, WellTypedAttributesAreUsed) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  plan::Plan p = one_op_plan(ir::OpType::HardSigmoid, {{"alpha", 0.25f}, {"beta", 0.375f}});
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 1;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(p), eo);
  Tensor x({1, 8, 6, 10});
  for (size_t i = 0; i < x.data.size(); ++i) x.data[i] = float(int(i * 37 % 101) - 50) * 0.1f;  // -5 .. 5
  auto ctx = engine->create_context();
  ctx->set_input("x", rt::ConstTensorView(x));
  ctx->run();
  const auto y = ctx->output("act");
  for (size_t i = 0; i < x.data.size(); ++i)
    ASSERT_NEAR(y[i], std::clamp(0.25f * x.data[i] + 0.375f, 0.f, 1.f), 1e-6f) << "element " << i;
}

}  // namespace
}  // namespace vilrt::vktest
