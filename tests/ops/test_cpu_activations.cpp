// Every activation of the op table on the CPU backend, against the reference kernels: as a conv
// epilogue (FusedConv, odd channel counts) and, for activations with an IR op, as a standalone
// element-wise kernel; at every ISA level this CPU has (scalar and SIMD paths: the element counts
// leave a partial vector tail). An activation the table marks unsupported on the CPU is not run.
// Bound: FP32, max|cpu - ref| <= 1e-4 * max|ref|.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"
#include "vilrt/reference/kernels.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

using ir::OpType;

Tensor rnd(Shape s, uint64_t seed, float lo, float hi) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, lo, hi);
  return t;
}

// One-node graph: input "x" (and weights), output of the node.
struct OneNode {
  ir::Graph g;
  Tensor x;
};

OneNode conv_case(const ir::ActivationInfo& a) {
  OneNode o;
  const int64_t c = 13, oc = 11;
  o.x = rnd({1, c, 7, 9}, 3, -3.f, 3.f);
  o.g.add_input("x", o.x.shape);
  o.g.add_weight("w", rnd({oc, c, 3, 3}, 4, -0.5f, 0.5f));
  o.g.add_weight("b", rnd({oc}, 5, -1.f, 1.f));
  ir::Attrs at{{"strides", std::vector<int64_t>{1, 1}}, {"pads", std::vector<int64_t>{1, 1, 1, 1}},
               {"dilations", std::vector<int64_t>{1, 1}}, {"group", int64_t(1)}, {"activation", std::string(a.name)},
               {"alpha", 0.3f}, {"beta", 0.4f}};
  o.g.add_output(o.g.add_node(OpType::FusedConv, "k", {"x", "w", "b"}, at));
  ir::verify(o.g);
  return o;
}

OneNode unary_case(const ir::ActivationInfo& a) {
  OneNode o;
  o.x = rnd({1, 13, 5, 7}, 6, -4.f, 4.f);
  o.g.add_input("x", o.x.shape);
  ir::Attrs at;
  if (a.select_attr) at[a.select_attr] = std::string(a.select_value);
  if (a.act == ir::Activation::HardSigmoid) at = {{"alpha", 0.3f}, {"beta", 0.4f}};
  o.g.add_output(o.g.add_node(a.op, "k", {"x"}, at));
  ir::verify(o.g);
  return o;
}

void check(const OneNode& o, rt::CpuIsa isa, const std::string& what) {
  const ir::Node& node = o.g.nodes.at(0);
  std::vector<const Tensor*> ins{&o.x};
  for (size_t i = 1; i < node.inputs.size(); ++i) ins.push_back(&o.g.weights.at(node.inputs[i]));
  const Tensor want = ref::run_node(node, ins).at(0);
  compiler::CompileOptions co;
  co.concat_elimination = false;
  for (const auto& p : compiler::default_pipeline())
    if (std::string(p.name) != "eliminate_dead_code") co.disable_passes.push_back(p.name);
  auto plan = compiler::compile(o.g, co).plan;
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.cpu.isa = isa;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(plan), eo);
  auto ctx = engine->create_context();
  ctx->set_input("x", rt::ConstTensorView(o.x));
  ctx->run();
  const auto got = ctx->output(o.g.outputs[0]);
  ASSERT_EQ(got.size(), want.data.size()) << what;
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_TRUE(std::isfinite(got[i])) << what << " element " << i;
    d = std::max(d, std::fabs(double(got[i]) - want.data[i]));
    m = std::max(m, double(std::fabs(want.data[i])));
  }
  EXPECT_LE(d / m, 1e-4) << what << "; " << engine->describe();
}

TEST(CpuActivations, EveryActivationMatchesTheReference) {
  int ran = 0;
  for (rt::CpuIsa isa : {rt::CpuIsa::Scalar, rt::CpuIsa::Avx2, rt::CpuIsa::Avx512}) {
    if (!cpu::isa_supported(isa)) continue;
    for (const auto& a : ir::all_activations()) {
      if (!a.cpu) continue;  // marked unsupported on the CPU by the op table
      check(conv_case(a), isa, fmt::format("FusedConv activation={} isa={}", a.name, rt::to_string(isa)));
      if (a.act != ir::Activation::None)
        check(unary_case(a), isa, fmt::format("{} ({}) isa={}", ir::op_name(a.op), a.name, rt::to_string(isa)));
      ++ran;
    }
  }
  EXPECT_GE(ran, int(ir::all_activations().size())) << "the scalar level runs every activation the CPU implements";
}

}  // namespace
}  // namespace vilrt
