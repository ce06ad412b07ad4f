// Padded channel planes (CompileOptions::pad_planes): a CPU plan whose 4-KiB-multiple planes carry
// spare elements must give the reference executor's output through every kind of reader and writer
// that meets them — dense and depthwise convs, the slices of an eliminated Concat, a residual Add, a
// bilinear x2 resize, global pooling with a broadcast Mul, Reshapes (whose ends stay dense) — with the
// graph passes on and off, FP32 and FP16 storage, on 1 and 2 threads; and the same plan compiled
// dense must agree with it. The test first checks that the plan really has padded bindings.
#include <gtest/gtest.h>

#include <cmath>

#include "passes.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

using testing_cpu::rnd;

// x [1,13,32,64] (H*W = 2048: padded) -> ... -> y [1,5,64,128] (a graph output: dense)
ir::Graph padded_graph() {
  using ir::OpType;
  using I = std::vector<int64_t>;
  ir::Graph g;
  g.add_input("x", {1, 13, 32, 64});
  g.add_weight("wa", rnd({16, 13, 3, 3}, 1, -0.3f, 0.3f));
  g.add_weight("ba", rnd({16}, 2));
  g.add_weight("wb", rnd({8, 13, 1, 1}, 3, -0.5f, 0.5f));
  g.add_weight("wd", rnd({24, 1, 3, 3}, 4));
  g.add_weight("wy", rnd({5, 24, 1, 1}, 5, -0.4f, 0.4f));
  g.add_weight("by", rnd({5}, 6));
  const auto a = g.add_node(OpType::FusedConv, "a", {"x", "wa", "ba"}, {{"pads", I{1, 1, 1, 1}}, {"activation", std::string("relu")}});
  const auto b = g.add_node(OpType::FusedConv, "b", {"x", "wb"}, {});
  const auto c = g.add_node(OpType::Concat, "c", {a, b}, {{"axis", int64_t(1)}});
  const auto d = g.add_node(OpType::FusedConv, "d", {c, "wd"}, {{"pads", I{1, 1, 1, 1}}, {"group", int64_t(24)}});
  const auto e = g.add_node(OpType::Add, "e", {d, c});
  const auto f = g.add_node(OpType::Resize, "f", {e},
                            {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string("half_pixel")},
                             {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
  const auto p = g.add_node(OpType::GlobalAveragePool, "p", {f});
  const auto m = g.add_node(OpType::Mul, "m", {f, p});
  const auto r3 = g.add_node(OpType::Reshape, "r3", {m}, {{"shape", I{1, 24, 64 * 128}}});
  const auto r4 = g.add_node(OpType::Reshape, "r4", {r3}, {{"shape", I{1, 24, 64, 128}}});
  g.add_output(g.add_node(OpType::FusedConv, "y", {r4, "wy", "by"}, {}));
  ir::verify(g);
  return g;
}

int padded_bindings(const plan::Plan& p) {
  int n = 0;
  for (const auto& b : p.bindings)
    if (b.layout == plan::Layout::Plain && b.shape.size() == 4 && b.strides[1] == b.shape[2] * b.shape[3] + compiler::kPlanePadElements) ++n;
  return n;
}

std::vector<float> run(const plan::Plan& p, const Tensor& x, int threads) {
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = threads;
  eo.log_config = false;
  auto e = rt::Engine::create(p, eo);
  auto ctx = e->create_context();
  ctx->set_input("x", rt::ConstTensorView(x));
  ctx->run();
  const auto y = ctx->output("y");
  return {y.begin(), y.end()};
}

double rel_err(const std::vector<float>& got, const std::vector<float>& want) {
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < got.size(); ++i) {
    d = std::max(d, double(std::fabs(got[i] - want[i])));
    m = std::max(m, double(std::fabs(want[i])));
  }
  return d / m;
}

struct Case { bool passes, fp16; };
class PaddedPlanes : public ::testing::TestWithParam<Case> {};

TEST_P(PaddedPlanes, MatchReferenceAndDensePlan) {
  const Case c = GetParam();
  const ir::Graph g = padded_graph();
  const Tensor x = rnd({1, 13, 32, 64}, 11);
  const Tensor want = ref::Executor(g).run({{"x", x}}).at("y");
  compiler::CompileOptions co;
  co.fp16 = c.fp16;
  if (!c.passes) co.disable_passes = testing_cpu::passes_but_dead_code();
  co.pad_planes = true;
  const auto padded = compiler::compile(g, co);
  co.pad_planes = false;
  const auto dense = compiler::compile(g, co);
  ASSERT_GE(padded.summary.padded_planes, 3) << "the graph's 32x64 and 64x128 tensors should be padded";
  ASSERT_GE(padded_bindings(padded.plan), 3);
  EXPECT_EQ(padded_bindings(dense.plan), 0);
  EXPECT_GT(padded.summary.concats_eliminated, 0) << "the Concat's producers should write padded slices";
  plan::verify(padded.plan);  // the dataflow check sees the slices cover the Concat's planes
  const double tol = c.fp16 ? 1e-2 : 1e-4;
  const auto d1 = run(dense.plan, x, 1);
  ASSERT_EQ(d1.size(), want.data.size());
  EXPECT_LE(rel_err(d1, want.data), tol);
  for (int threads : {1, 2}) {
    const auto got = run(padded.plan, x, threads);
    ASSERT_EQ(got.size(), want.data.size());
    EXPECT_LE(rel_err(got, want.data), tol) << threads << " threads";
    EXPECT_LE(rel_err(got, d1), c.fp16 ? 1e-3 : 1e-5) << "padded vs dense plan, " << threads << " threads";
  }
}

// A 1x1 conv -> stride-2 depthwise pair whose intermediate (64 x 64x320 FP32, 5.2 MB, planes of 80 KiB; depthwise
// rows of 160, wider than the narrow-plane path's) is padded: the backend must still fuse it (the fused op never writes the intermediate) and match the reference.
TEST(PaddedPlanes, PointwiseDepthwiseStillFuses) {
  using I = std::vector<int64_t>;
  ir::Graph g;
  g.add_input("x", {1, 13, 64, 320});
  g.add_weight("w1", rnd({64, 13, 1, 1}, 1, -0.5f, 0.5f));
  g.add_weight("b1", rnd({64}, 2));
  g.add_weight("w2", rnd({64, 1, 3, 3}, 3));
  g.add_weight("b2", rnd({64}, 4));
  const auto e = g.add_node(ir::OpType::FusedConv, "pw", {"x", "w1", "b1"}, {{"activation", std::string("relu")}});
  g.add_output(g.add_node(ir::OpType::FusedConv, "y", {e, "w2", "b2"},
                          {{"strides", I{2, 2}}, {"pads", I{1, 1, 1, 1}}, {"group", int64_t(64)}, {"activation", std::string("relu")}}));
  ir::verify(g);
  const Tensor x = rnd({1, 13, 64, 320}, 11);
  const Tensor want = ref::Executor(g).run({{"x", x}}).at("y");
  compiler::CompileOptions co;
  co.pad_planes = true;
  co.disable_passes = testing_cpu::passes_but_dead_code();
  const auto r = compiler::compile(g, co);
  ASSERT_EQ(r.summary.padded_planes, 1);
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.log_config = false;
  auto eng = rt::Engine::create(r.plan, eo);
  EXPECT_NE(eng->describe().find("1 pointwise->depthwise fused"), std::string::npos) << eng->describe();
  EXPECT_LE(rel_err(run(r.plan, x, 2), want.data), 1e-4);
}

INSTANTIATE_TEST_SUITE_P(All, PaddedPlanes,
                         ::testing::Values(Case{true, false}, Case{false, false}, Case{true, true}, Case{false, true}),
                         [](const auto& i) { return std::string(i.param.passes ? "passes" : "nopasses") + (i.param.fp16 ? "_fp16" : "_fp32"); });

}  // namespace
}  // namespace vilrt
