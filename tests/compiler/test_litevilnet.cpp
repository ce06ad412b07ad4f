// The built-in LiteViLNet (96x320) through the compiler: what the passes leave, and the compiled
// plan (plain plan executor, FP32 and FP16 storage) against the reference executor on the
// uncompiled graph.
#include <chrono>
#include <set>

#include "test_util.h"
#include "litevilnet_fixture.h"
#include "vilrt/models/litevilnet.h"

namespace vilrt::testing {
namespace {

using namespace vilrt::compiler;

// These tests exercise the packed (NC4HW4) lowering; Auto picks it only for the Vulkan backend.
CompileOptions packed() {
  CompileOptions o;
  o.layout = LayoutPolicy::Packed;
  return o;
}

const ir::Graph& net() { return fixtures::litevilnet_96x320(); }  // tests/common/litevilnet_fixture.h

const CompileResult& compiled() {
  static const CompileResult r = compile(net(), packed());
  return r;
}

const std::map<std::string, Tensor>& inputs() {
  static const auto in = random_inputs(net(), 21);
  return in;
}

const std::map<std::string, Tensor>& reference() {
  static const auto out = ref::Executor(net()).run(inputs());
  return out;
}

TEST(LiteViLNet, PassesLeaveNoBatchNormDropoutAuxOrStandaloneActivationAfterConv) {
  const ir::Graph& g = compiled().optimized;
  std::set<std::string> produced_by_conv;
  for (const auto& n : g.nodes) {
    EXPECT_NE(n.op, ir::OpType::BatchNorm) << n.name;
    EXPECT_NE(n.op, ir::OpType::Dropout) << n.name;
    EXPECT_NE(n.op, ir::OpType::Identity) << n.name;
    EXPECT_FALSE(n.training_only) << n.name;
    EXPECT_NE(n.name.rfind("aux.", 0), 0u) << n.name;
    if (n.op == ir::OpType::FusedConv || n.op == ir::OpType::Conv) produced_by_conv.insert(n.outputs[0]);
  }
  for (const auto& n : g.nodes)
    if (ir::is_unary_elementwise(n.op)) EXPECT_FALSE(produced_by_conv.count(n.inputs[0])) << n.name << " follows a conv";
  EXPECT_TRUE(g.training_outputs.empty());
  for (const auto& [name, w] : g.weights) EXPECT_EQ(name.rfind("aux.", 0), std::string::npos) << name;
  // the dedicated ops LiteViLNet's blocks become
  EXPECT_EQ(count_op(g, ir::OpType::Eca), 5);
  EXPECT_EQ(count_op(g, ir::OpType::CoordAttention), 5);
  EXPECT_EQ(count_op(g, ir::OpType::GlobalQueryAttention), 5);
  EXPECT_EQ(count_op(g, ir::OpType::SqueezeExcite), 8);  // MobileNetV3-Large's SE blocks
  EXPECT_EQ(count_op(g, ir::OpType::Softmax) + count_op(g, ir::OpType::MatMul) + count_op(g, ir::OpType::GateBlend), 0);
}

TEST(LiteViLNet, OptimizedGraphMatchesReference) {
  const auto out = ref::Executor(compiled().optimized).run(inputs());
  EXPECT_LE(rel_diff(out.at("logits"), reference().at("logits")), 1e-5);
}

TEST(LiteViLNet, Fp32PlanMatchesReference) {
  const auto got = plan_exec::run_plan(compiled().plan, inputs());
  const double d = rel_diff(got.at("logits"), reference().at("logits"));
  std::printf("LiteViLNet 96x320 fp32 plan vs reference: max |diff| / max |ref| = %.3g\n", d);
  EXPECT_LE(d, 1e-5);
}

TEST(LiteViLNet, ArenaReuseAtLeastThreeTimesSmaller) {
  const auto& s = compiled().summary;
  std::printf("%s", format_summary(compiled()).c_str());
  EXPECT_GT(s.arena_bytes, 0u);
  EXPECT_GE(double(s.no_reuse_bytes), 3.0 * double(s.arena_bytes));
  EXPECT_EQ(s.reorders, 3);  // rgb and geo into NC4HW4, logits back to plain
  EXPECT_EQ(s.concats_eliminated, 9);  // 5 gate inputs, 4 decoder skips
}

TEST(LiteViLNet, Fp16PlanRunsWithFp16StorageAndStaysClose) {
  CompileOptions o = packed();
  o.fp16 = true;
  const auto r = compile(net(), o);
  size_t f16_weights = 0;
  for (const auto& w : r.plan.weight_refs) f16_weights += w.dtype == plan::DType::F16;
  EXPECT_GT(f16_weights, 100u);
  for (const auto& k : r.plan.kernels)
    if (k.kind == plan::KernelKind::LayerNorm || k.kind == plan::KernelKind::GlobalQueryAttention) {
      EXPECT_EQ(k.storage, plan::DType::F32) << k.name;
      EXPECT_FALSE(k.fp32_reason.empty()) << k.name;
    }
  EXPECT_LT(r.summary.arena_bytes, compiled().summary.arena_bytes);
  const auto got = plan_exec::run_plan(r.plan, inputs());
  const double d = rel_diff(got.at("logits"), reference().at("logits"));
  std::printf("LiteViLNet 96x320 fp16-storage plan vs fp32 reference: %.3g\n", d);
  EXPECT_LE(d, 3e-2);
}

TEST(LiteViLNet, DeterministicAndRoundTrips) {
  const auto a = plan::serialize(compiled().plan);
  const auto b = plan::serialize(compile(net(), packed()).plan);
  EXPECT_EQ(a, b);
  const plan::Plan back = plan::deserialize(a, "litevilnet");
  EXPECT_EQ(plan::serialize(back), a);
  EXPECT_EQ(back.model_hash, model_hash(net()));
  EXPECT_NE(plan::describe_plan(back).find("GlobalQueryAttention"), std::string::npos);
}

}  // namespace
}  // namespace vilrt::testing
