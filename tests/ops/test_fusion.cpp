// Epilogue fusion driven by the op table: an activation op after a conv (its ir::activation_of row)
// is folded into the conv's epilogue, with its parameters; the compiled plan runs on the CPU backend
// and matches the reference executor on the unfused graph (FP32, max|cpu - ref| <= 1e-4 * max|ref|).
#include <gtest/gtest.h>

#include <cmath>

#include "vilrt/compiler/compile.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

using ir::OpType;

Tensor rnd(Shape s, uint64_t seed, float lo, float hi) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, lo, hi);
  return t;
}

// x -> Conv (13 -> 11 channels, 3x3) -> `tail` (adds nodes reading "c", returns the output name).
template <typename F>
ir::Graph conv_then(F tail) {
  ir::Graph g;
  g.add_input("x", {1, 13, 7, 9});
  g.add_weight("w", rnd({11, 13, 3, 3}, 21, -0.5f, 0.5f));
  g.add_weight("b", rnd({11}, 22, -1.f, 1.f));
  const std::string c = g.add_node(OpType::Conv, "conv", {"x", "w", "b"},
                                   {{"pads", std::vector<int64_t>{1, 1, 1, 1}}, {"strides", std::vector<int64_t>{1, 1}}});
  g.add_output(tail(g, c));
  ir::verify(g);
  return g;
}

// Compiles g, expects one conv kernel with activation `want`, and compares with the reference.
plan::Plan compile_and_check(const ir::Graph& g, ir::Activation want) {
  auto r = compiler::compile(g);
  const auto& p = r.plan;
  EXPECT_EQ(p.kernels.size(), 1u) << compiler::format_summary(r, true);
  if (p.kernels.empty()) return p;
  EXPECT_TRUE(plan::is_conv_kind(p.kernels[0].kind));
  EXPECT_EQ(p.kernels[0].epilogue.activation, want) << plan::to_string(p.kernels[0].epilogue.activation);
  const Tensor x = rnd({1, 13, 7, 9}, 23, -3.f, 3.f);
  const auto want_out = ref::Executor(g).run({{"x", x}}).at(g.outputs[0]);
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.log_config = false;
  auto engine = rt::Engine::create(plan::Plan(p), eo);
  auto ctx = engine->create_context();
  ctx->set_input("x", rt::ConstTensorView(x));
  ctx->run();
  const auto got = ctx->output(g.outputs[0]);
  EXPECT_EQ(got.size(), want_out.data.size());
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < got.size() && i < want_out.data.size(); ++i) {
    d = std::max(d, std::fabs(double(got[i]) - want_out.data[i]));
    m = std::max(m, double(std::fabs(want_out.data[i])));
  }
  EXPECT_LE(d / m, 1e-4);
  return p;
}

TEST(EpilogueFusion, ReluFoldsIntoTheConv) {
  const auto g = conv_then([](ir::Graph& g, const std::string& c) { return g.add_node(OpType::Relu, "act", {c}); });
  compile_and_check(g, ir::Activation::Relu);
}

TEST(EpilogueFusion, GeluTanhIsSelectedByItsAttribute) {
  const auto g = conv_then([](ir::Graph& g, const std::string& c) {
    return g.add_node(OpType::Gelu, "act", {c}, {{"approximate", std::string("tanh")}});
  });
  compile_and_check(g, ir::Activation::GeluTanh);
}

TEST(EpilogueFusion, HardSigmoidCarriesItsParameters) {
  const auto g = conv_then([](ir::Graph& g, const std::string& c) {
    return g.add_node(OpType::HardSigmoid, "act", {c}, {{"alpha", 0.3f}, {"beta", 0.4f}});
  });
  const auto p = compile_and_check(g, ir::Activation::HardSigmoid);
  ASSERT_EQ(p.kernels.size(), 1u);
  EXPECT_EQ(p.kernels[0].epilogue.alpha, 0.3f);
  EXPECT_EQ(p.kernels[0].epilogue.beta, 0.4f);
}

TEST(EpilogueFusion, SigmoidMulIsSiLUAndFoldsIntoTheConv) {
  for (bool sigmoid_first : {false, true}) {
    const auto g = conv_then([&](ir::Graph& g, const std::string& c) {
      const std::string s = g.add_node(OpType::Sigmoid, "sig", {c});
      return g.add_node(OpType::Mul, "mul", sigmoid_first ? std::vector<std::string>{s, c} : std::vector<std::string>{c, s});
    });
    compile_and_check(g, ir::Activation::SiLU);
  }
}

TEST(EpilogueFusion, SiLUWithoutAConvIsOneElementwiseKernel) {
  ir::Graph g;
  g.add_input("x", {1, 13, 7, 9});
  const std::string s = g.add_node(OpType::Sigmoid, "sig", {"x"});
  g.add_output(g.add_node(OpType::Mul, "mul", {s, "x"}));
  ir::verify(g);
  const auto p = compiler::compile(g).plan;
  ASSERT_EQ(p.kernels.size(), 1u);
  EXPECT_EQ(p.kernels[0].kind, plan::KernelKind::SiLU);
}

TEST(EpilogueFusion, SigmoidOfAnotherTensorIsNotSiLU) {
  ir::Graph g;
  g.add_input("x", {1, 13, 7, 9});
  g.add_input("y", {1, 13, 7, 9});
  const std::string s = g.add_node(OpType::Sigmoid, "sig", {"y"});
  g.add_output(g.add_node(OpType::Mul, "mul", {"x", s}));
  ir::verify(g);
  for (const auto& k : compiler::compile(g).plan.kernels) EXPECT_NE(k.kind, plan::KernelKind::SiLU);
}

}  // namespace
}  // namespace vilrt
