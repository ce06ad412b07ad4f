// The CPU backend's fusions against the reference executor. Pointwise -> depthwise: stride-2 and
// stride-1 pairs with intermediates large enough to be fused, odd sizes, FP32 and FP16 storage, fused
// and unfused engines, and a chain whose memory plan may hand the depthwise output the 1x1 conv's
// input storage (fusion must then be skipped, results unchanged). Squeeze-excite -> 1x1 conv: odd
// channel counts, several pixel tiles and tile groups, a residual, FP32 and FP16 storage, and a
// chain after a depthwise conv (whose dead output the planner may give the 1x1 conv). Dense (row-mode)
// conv -> depthwise (-> project, + the dense conv's output): the stem block. Global-query attention
// with its K / V projections folded in.
#include <gtest/gtest.h>

#include <cmath>

#include "passes.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

using testing_cpu::rnd;

ir::Graph pair_graph(int64_t cin, int64_t cexp, int64_t h, int64_t w, int64_t k, int64_t s, bool chain) {
  ir::Graph g;
  g.add_input("x", {1, cin, h, w});
  std::string in = "x";
  if (chain) {  // a 3x3 conv first: its output dies at the 1x1 conv, so the planner may reuse it
    g.add_weight("w0", rnd({cin, cin, 3, 3}, 7, -0.3f, 0.3f));
    in = g.add_node(ir::OpType::FusedConv, "c0", {"x", "w0"},
                    {{"pads", std::vector<int64_t>{1, 1, 1, 1}}, {"activation", std::string("relu")}});
  }
  g.add_weight("w1", rnd({cexp, cin, 1, 1}, 1, -0.5f, 0.5f));
  g.add_weight("b1", rnd({cexp}, 2));
  g.add_weight("w2", rnd({cexp, 1, k, k}, 3));
  g.add_weight("b2", rnd({cexp}, 4));
  const auto e = g.add_node(ir::OpType::FusedConv, "pw", {in, "w1", "b1"}, {{"activation", std::string("hardswish")}});
  g.add_output(g.add_node(ir::OpType::FusedConv, "dw", {e, "w2", "b2"},
                          {{"strides", std::vector<int64_t>{s, s}}, {"pads", std::vector<int64_t>{k / 2, k / 2, k / 2, k / 2}},
                           {"group", cexp}, {"activation", std::string("relu")}}));
  ir::verify(g);
  return g;
}

// Runs `plan` (graph g, input "x") on fused and unfused 2-thread CPU engines, at this CPU's best
// kernel level and (fused) at the portable scalar level, and checks each against the reference output
// `want` (relative max error 1e-4, FP16 storage 1e-2); the fused engines' description must contain
// `fused_line` unless it is empty.
void check_fused_and_unfused(const plan::Plan& plan, const ir::Graph& g, const Tensor& x, const Tensor& want, bool fp16,
                             const std::string& fused_line, const Tensor* q = nullptr) {
  for (int run = 0; run < 3; ++run) {
    const bool fuse = run != 1;
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = 2;
    eo.cpu.fuse = fuse;
    if (run == 2) eo.cpu.isa = rt::CpuIsa::Scalar;
    eo.log_config = false;
    auto e = rt::Engine::create(plan, eo);
    if (fuse && !fused_line.empty()) EXPECT_NE(e->describe().find(fused_line), std::string::npos) << e->describe();
    auto ctx = e->create_context();
    ctx->set_input("x", rt::ConstTensorView(x));
    if (q) ctx->set_input("q", rt::ConstTensorView(*q));
    ctx->run();
    const auto got = ctx->output(g.outputs[0]);
    ASSERT_EQ(got.size(), want.data.size());
    double d = 0, m = 1e-30;
    for (size_t i = 0; i < got.size(); ++i) {
      d = std::max(d, double(std::fabs(got[i] - want.data[i])));
      m = std::max(m, double(std::fabs(want.data[i])));
    }
    EXPECT_LE(d / m, fp16 ? 1e-2 : 1e-4) << "fuse " << fuse << "; " << e->describe();
  }
}

// Compiles g (input "x" of shape xs, seeded; plain layout, FP16 storage if asked) and checks it as above.
void check_graph(const ir::Graph& g, Shape xs, uint64_t seed, bool fp16, const std::string& fused_line) {
  const Tensor x = rnd(std::move(xs), seed);
  const Tensor want = ref::Executor(g).run({{"x", x}}).at(g.outputs[0]);
  compiler::CompileOptions co;
  co.fp16 = fp16;
  co.layout = compiler::LayoutPolicy::Plain;
  check_fused_and_unfused(compiler::compile(g, co).plan, g, x, want, fp16, fused_line);
}

struct Case {
  int64_t cin, cexp, h, w, k, s;
  bool chain, fp16;
  bool narrow = false;  // depthwise rows <= cpu::kDwNarrowMax: left unfused
};

class PwDwFusion : public ::testing::TestWithParam<Case> {};

TEST_P(PwDwFusion, MatchesReferenceFusedAndUnfused) {
  const Case c = GetParam();
  const ir::Graph g = pair_graph(c.cin, c.cexp, c.h, c.w, c.k, c.s, c.chain);
  const Tensor x = rnd({1, c.cin, c.h, c.w}, 11);
  const Tensor want = ref::Executor(g).run({{"x", x}}).at(g.outputs[0]);
  compiler::CompileOptions co;
  co.fp16 = c.fp16;
  co.layout = compiler::LayoutPolicy::Plain;
  co.disable_passes = testing_cpu::passes_but_dead_code();
  const plan::Plan plan = compiler::compile(g, co).plan;
  check_fused_and_unfused(plan, g, x, want, c.fp16,
                          c.chain ? "" : c.narrow ? "0 pointwise->depthwise fused" : "1 pointwise->depthwise fused");
}

// Intermediates: 64x70x301 f32 (5.1 MiB, s2 to 151 columns), 56x211x403 f32 (18.2 MiB, s1: fused from
// 6 MiB), 48x200x230 f32 (8.4 MiB, s1 5x5: each band keeps 4 expanded rows of the one before),
// 128x70x301 f16 (5.1 MiB, s2); 64x130x161 f32 (5.1 MiB, s2 to 81 columns: narrow, not fused).
INSTANTIATE_TEST_SUITE_P(All, PwDwFusion,
                         ::testing::Values(Case{13, 64, 70, 301, 3, 2, false, false}, Case{13, 64, 70, 301, 5, 2, false, false},
                                           Case{9, 56, 211, 403, 3, 1, false, false},
                                           Case{11, 48, 200, 230, 5, 1, false, false}, Case{13, 64, 70, 301, 3, 2, true, false},
                                           Case{13, 128, 70, 301, 3, 2, false, true}, Case{13, 64, 130, 161, 3, 2, false, false, true}));

// Expand 1x1 -> depthwise -> project 1x1 (+ the block input): the whole inverted residual as one op,
// the project reading each band's depthwise output from scratch.
struct BlockCase {
  int64_t cin, cexp, cout, h, w, k, s;
  bool res, fp16;
};

class PwDwPwFusion : public ::testing::TestWithParam<BlockCase> {};

TEST_P(PwDwPwFusion, MatchesReferenceFusedAndUnfused) {
  const BlockCase c = GetParam();
  ir::Graph g = pair_graph(c.cin, c.cexp, c.h, c.w, c.k, c.s, false);
  const std::string dw = g.outputs[0];
  g.outputs.clear();
  g.add_weight("wp", rnd({c.cout, c.cexp, 1, 1}, 5, -0.3f, 0.3f));
  g.add_weight("bp", rnd({c.cout}, 6));
  std::string out = g.add_node(ir::OpType::FusedConv, "project", {dw, "wp", "bp"}, {{"activation", std::string("none")}});
  if (c.res) out = g.add_node(ir::OpType::Add, "add", {out, "x"}, {});  // folded into the project's epilogue
  g.add_output(out);
  ir::verify(g);
  check_graph(g, {1, c.cin, c.h, c.w}, 11, c.fp16, "1 pointwise->depthwise fused (1 with their project pointwise)");
}

// s2 to 151 columns (64 ch, 5.1 MiB expanded: 2 output rows per band), s1 at 211x403 with the
// residual (56 ch: 2 rows per band fit), s1 5x5 with 30 outputs (a partial channel block), FP16
// storage with the residual (112 ch at 96x312, 6.4 MiB), and a 2.7 MiB block (24 ch at 96x312): fused
// only because the project conv joins (a pair alone needs 6 MiB at stride 1).
INSTANTIATE_TEST_SUITE_P(All, PwDwPwFusion,
                         ::testing::Values(BlockCase{13, 64, 24, 70, 301, 3, 2, false, false}, BlockCase{9, 56, 9, 211, 403, 3, 1, true, false},
                                           BlockCase{11, 48, 30, 200, 230, 5, 1, false, false},
                                           BlockCase{24, 112, 24, 96, 312, 3, 1, true, true},
                                           BlockCase{8, 24, 8, 96, 312, 3, 1, true, false}));

// A dense conv the GEMM conv runs by rows (the stem: 3x3 s2 from 3 channels) -> depthwise (-> project
// 1x1, + the dense conv's output as the residual: MobileNetV3's first block): one banded op whose
// producer rows come from fill_window + the row micro-kernel; with the residual the producer's output
// is never written (read back from the band's scratch).
struct DenseCase {
  int64_t cin, c, cout, h, w, k0, s0, k, s;
  bool project, res, fp16;
};

class ConvDwFusion : public ::testing::TestWithParam<DenseCase> {};

TEST_P(ConvDwFusion, MatchesReferenceFusedAndUnfused) {
  const DenseCase c = GetParam();
  ir::Graph g;
  g.add_input("x", {1, c.cin, c.h, c.w});
  g.add_weight("w0", rnd({c.c, c.cin, c.k0, c.k0}, 21, -0.4f, 0.4f));
  g.add_weight("b0", rnd({c.c}, 22));
  const auto stem = g.add_node(ir::OpType::FusedConv, "stem", {"x", "w0", "b0"},
                               {{"strides", std::vector<int64_t>{c.s0, c.s0}},
                                {"pads", std::vector<int64_t>{c.k0 / 2, c.k0 / 2, c.k0 / 2, c.k0 / 2}},
                                {"activation", std::string("hardswish")}});
  g.add_weight("wd", rnd({c.c, 1, c.k, c.k}, 23));
  g.add_weight("bd", rnd({c.c}, 24));
  std::string out = g.add_node(ir::OpType::FusedConv, "dw", {stem, "wd", "bd"},
                               {{"strides", std::vector<int64_t>{c.s, c.s}}, {"pads", std::vector<int64_t>{c.k / 2, c.k / 2, c.k / 2, c.k / 2}},
                                {"group", c.c}, {"activation", std::string("relu")}});
  if (c.project) {
    g.add_weight("wp", rnd({c.cout, c.c, 1, 1}, 25, -0.3f, 0.3f));
    g.add_weight("bp", rnd({c.cout}, 26));
    out = g.add_node(ir::OpType::FusedConv, "project", {out, "wp", "bp"}, {{"activation", std::string("none")}});
    if (c.res) out = g.add_node(ir::OpType::Add, "add", {out, stem}, {});  // folded into the project's epilogue
  }
  g.add_output(out);
  ir::verify(g);
  check_graph(g, {1, c.cin, c.h, c.w}, 27, c.fp16,
              c.project ? "1 conv->depthwise fused (1 with their project pointwise)" : "1 conv->depthwise fused (0 with");
}

// The stem block at 301x451 (s2 to 151x226, 2.1 MiB: odd sizes, a partial last tile) with and without
// the residual, and with FP16 storage at 451x641 (2.2 MiB); a stride-1 5 -> 24 3x3 producer at 97x311
// feeding an s2 5x5 depthwise and a project to 8; a 3 -> 32 stem at 301x601 feeding an s2 depthwise
// alone (5.5 MiB, 151 output columns: wider than the narrow-plane path).
INSTANTIATE_TEST_SUITE_P(All, ConvDwFusion,
                         ::testing::Values(DenseCase{3, 16, 16, 301, 451, 3, 2, 3, 1, true, true, false},
                                           DenseCase{3, 16, 16, 301, 451, 3, 2, 3, 1, true, false, false},
                                           DenseCase{3, 16, 16, 451, 641, 3, 2, 3, 1, true, true, true},
                                           DenseCase{5, 24, 8, 97, 311, 3, 1, 5, 2, true, false, false},
                                           DenseCase{3, 32, 0, 301, 601, 3, 2, 3, 2, false, false, false}));

// Global-query attention over two 1x1 projections of x (K and V, with biases): folded into the
// attention (qk = Wk^T q, the attention over x itself, then Wv u + bv), the projections never run.
struct GqaCase {
  int64_t cin, d, h, w;
  bool fp16;
  bool bf16 = false;  // a bf16 plan with every conv allowed BF16: folded from the BF16 weights
  // 0: K and V just before the attention, of x. 1: a conv of x (a second output) between them and the
  // attention. 2: K and V of an intermediate g that is dead after them, then a conv whose output the
  // memory plan may put into g's storage before the attention runs (folding must then be refused).
  int between = 0;
};

class GqaKvFolding : public ::testing::TestWithParam<GqaCase> {};

TEST_P(GqaKvFolding, MatchesReferenceFusedAndUnfused) {
  const GqaCase c = GetParam();
  ir::Graph g;
  g.add_input("x", {1, c.cin, c.h, c.w});
  g.add_input("q", {1, c.d});
  g.add_weight("Wk", rnd({c.d, c.cin, 1, 1}, 31, -0.5f, 0.5f));
  g.add_weight("bk", rnd({c.d}, 32));
  g.add_weight("Wv", rnd({c.d, c.cin, 1, 1}, 33, -0.5f, 0.5f));
  g.add_weight("bv", rnd({c.d}, 34));
  g.add_weight("W1", rnd({c.cin, c.cin, 1, 1}, 37, -0.5f, 0.5f));
  g.add_weight("W2", rnd({c.cin, c.cin, 1, 1}, 38, -0.5f, 0.5f));
  std::string src = "x";
  if (c.between == 2) src = g.add_node(ir::OpType::FusedConv, "g", {"x", "W1"}, {{"activation", std::string("relu")}});
  const auto k = g.add_node(ir::OpType::FusedConv, "k", {src, "Wk", "bk"}, {{"activation", std::string("none")}});
  const auto v = g.add_node(ir::OpType::FusedConv, "v", {src, "Wv", "bv"}, {{"activation", std::string("none")}});
  std::string other;
  if (c.between == 1) other = g.add_node(ir::OpType::FusedConv, "h", {"x", "W2"}, {{"activation", std::string("relu")}});
  if (c.between == 2) {
    const auto h = g.add_node(ir::OpType::FusedConv, "h", {"x", "W2"}, {{"activation", std::string("relu")}});
    other = g.add_node(ir::OpType::FusedConv, "h2", {h, "W1"}, {{"activation", std::string("none")}});
  }
  g.add_output(g.add_node(ir::OpType::GlobalQueryAttention, "gqa", {"q", k, v}, {{"scale", 0.7f}}));
  if (!other.empty()) g.add_output(other);
  ir::verify(g);
  const Tensor x = rnd({1, c.cin, c.h, c.w}, 35), q = rnd({1, c.d}, 36);
  const Tensor want = ref::Executor(g).run({{"x", x}, {"q", q}}).at(g.outputs[0]);
  compiler::CompileOptions co;
  co.fp16 = c.fp16 || c.bf16;
  co.bf16 = c.bf16;
  co.bf16_all_convs = c.bf16;
  co.layout = compiler::LayoutPolicy::Plain;
  check_fused_and_unfused(compiler::compile(g, co).plan, g, x, want, co.fp16, c.between == 2 ? "" : "1 attention K/V projections folded",
                          &q);
}

// 13 -> 13 at 7x143 (1001 positions), 8 -> 8 at 192x624 (LiteViLNet's msfm.0: several softmax
// chunks), 21 inputs -> 17 channels at 24x78, FP16 storage at 96x312, 480 -> 480 at 12x39 (FP32, and a
// bf16 plan: msfm.4's projections run the BF16 kernel where the CPU has it, unfused); another conv
// between the projections and the attention, and an intermediate K/V input whose storage may be reused.
INSTANTIATE_TEST_SUITE_P(All, GqaKvFolding,
                         ::testing::Values(GqaCase{13, 13, 7, 143, false}, GqaCase{8, 8, 192, 624, false}, GqaCase{21, 17, 24, 78, false},
                                           GqaCase{12, 12, 96, 312, true}, GqaCase{480, 480, 12, 39, false},
                                           GqaCase{480, 480, 12, 39, false, true}, GqaCase{13, 13, 7, 143, false, false, 1},
                                           GqaCase{13, 13, 7, 143, false, false, 2}));

struct SeCase {
  int64_t c, cout, h, w;
  bool chain, fp16, res;
  bool keep = false;  // chain: the depthwise output is a graph output too (its storage is then never reused)
};

class SePwFusion : public ::testing::TestWithParam<SeCase> {};

TEST_P(SePwFusion, MatchesReferenceFusedAndUnfused) {
  const SeCase c = GetParam();
  ir::Graph g;
  g.add_input("x", {1, c.c, c.h, c.w});
  std::string in = "x";
  if (c.chain) {
    g.add_weight("wd", rnd({c.c, 1, 3, 3}, 5));
    in = g.add_node(ir::OpType::FusedConv, "dw", {"x", "wd"},
                    {{"pads", std::vector<int64_t>{1, 1, 1, 1}}, {"group", c.c}, {"activation", std::string("hardswish")}});
  }
  const int64_t s = (c.c + 3) / 4;
  g.add_weight("w1", rnd({s, c.c, 1, 1}, 6, -0.3f, 0.3f));
  g.add_weight("b1", rnd({s}, 7));
  g.add_weight("w2", rnd({c.c, s, 1, 1}, 8, -0.5f, 0.5f));
  g.add_weight("b2", rnd({c.c}, 9));
  const auto se = g.add_node(ir::OpType::SqueezeExcite, "se", {in, "w1", "b1", "w2", "b2"},
                             {{"activation", std::string("relu")}, {"gate", std::string("hardsigmoid")}, {"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  g.add_weight("wp", rnd({c.cout, c.c, 1, 1}, 10, -0.2f, 0.2f));
  g.add_weight("bp", rnd({c.cout}, 11));
  std::string out = g.add_node(ir::OpType::FusedConv, "pw", {se, "wp", "bp"}, {{"activation", std::string("none")}});
  if (c.res) {  // the block's residual: the project conv's output plus the block input
    out = g.add_node(ir::OpType::Add, "add", {out, "x"}, {});
  }
  g.add_output(out);
  if (c.keep) g.add_output(in);
  ir::verify(g);
  // (a chain without `keep` may have its 1x1 output planned into the dead depthwise output: not fused)
  check_graph(g, {1, c.c, c.h, c.w}, 12, c.fp16,
              !c.chain  ? "1 squeeze-excite->pointwise fused (0 pooled"
              : c.keep ? "1 squeeze-excite->pointwise fused (1 pooled by their depthwise)"
                       : "");
}

// 37 -> 21 at 13x17 (5 tiles, the last masked), 480 -> 160 at 12x39 (FP32 weights 300 KB: tile groups),
// with the residual folded into the conv, FP16 storage, and after a depthwise conv; that conv joins the
// op and pools the SE input in its epilogue where its output stays live (a graph output here, the
// block's residual in MobileNetV3): 72 channels at 48x156 (one work item per plane), 15
// and 11 channels at 37x101 (fewer planes than 8 per thread: row-block partials), FP16 storage, a
// residual.
INSTANTIATE_TEST_SUITE_P(All, SePwFusion,
                         ::testing::Values(SeCase{37, 21, 13, 17, false, false, false}, SeCase{480, 160, 12, 39, false, false, false},
                                           SeCase{40, 40, 24, 78, false, false, true}, SeCase{96, 40, 24, 78, false, true, false},
                                           SeCase{72, 40, 48, 156, true, false, false}, SeCase{72, 40, 48, 156, true, false, false, true},
                                           SeCase{15, 9, 37, 101, true, false, false, true}, SeCase{11, 11, 37, 101, true, false, true, true},
                                           SeCase{120, 40, 24, 78, true, true, false, true}));

}  // namespace
}  // namespace vilrt
