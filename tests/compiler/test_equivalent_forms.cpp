// The equivalent-forms pass on small graphs, one rule family per test: the reference executor gives
// the same outputs before and after (check_pass, 1e-5 relative), the rewrite produced the canonical
// form, and the whole pipeline then fuses it into the block's op. The exported PyTorch forms of the
// same rules are checked end to end by tests/zoo.
#include "test_util.h"

namespace vilrt::testing {
namespace {

using namespace vilrt::compiler;

ir::Graph pipeline(const ir::Graph& g0) {
  ir::Graph g = g0;
  ir::verify(g);
  PassContext ctx;
  run_passes(g, ctx, default_pipeline());
  return g;
}

TEST(EquivalentForms, ConstantFirstDivAndReciprocal) {
  G b;
  b.g.add_input("x", {1, 3, 4, 5});
  std::string y = b.op(OpType::Add, "add", {b.w("bias", {5}), "x"});
  y = b.op(OpType::Div, "div", {y, b.scalar("two", 2.f)});
  std::string s = b.op(OpType::Sqrt, "sq", {b.op(OpType::Add, "pos", {b.op(OpType::Mul, "sqr", {"x", "x"}), b.scalar("eps", 1.f)})});
  std::string r = b.op(OpType::Div, "rcp", {b.scalar("one", 1.f), s});
  b.g.add_output(b.op(OpType::Mul, "scaled", {y, r}));
  int n = 0;
  ir::Graph g = check_pass(b.g, normalize_equivalent_forms, &n);
  EXPECT_GE(n, 3);
  for (const auto& nd : g.nodes) {
    if (nd.op == OpType::Add || nd.op == OpType::Mul) EXPECT_FALSE(g.is_weight(nd.inputs[0])) << nd.name;
    if (nd.op == OpType::Div) EXPECT_FALSE(g.is_weight(nd.inputs[0])) << nd.name;
  }
  EXPECT_EQ(count_op(g, OpType::Div), 1);  // x/2 is a Mul; y * (1/s) is y / s
}

TEST(EquivalentForms, MeanWithoutKeepdimsAndSpatialMean) {
  G b;
  b.g.add_input("x", {1, 6, 4, 5});
  std::string m = b.op(OpType::ReduceMean, "m", {"x"}, {{"axes", std::vector<int64_t>{-2, -1}}, {"keepdims", int64_t(0)}});
  std::string h = b.op(OpType::ReduceMean, "mh", {"x"}, {{"axes", std::vector<int64_t>{2}}, {"keepdims", int64_t(0)}});
  b.g.add_output(b.op(OpType::Sigmoid, "s", {m}));
  b.g.add_output(h);
  ir::Graph g = check_pass(b.g, normalize_equivalent_forms);
  EXPECT_EQ(count_op(g, OpType::GlobalAveragePool), 1);
  for (const auto& nd : g.nodes)
    if (nd.op == OpType::ReduceMean) EXPECT_EQ(nd.attr_int("keepdims", 1), 1);
}

// SE with Linear layers on mean(dim=(2,3)): Gemm -> Relu -> Gemm -> HardSigmoid -> view -> Mul
TEST(EquivalentForms, LinearSqueezeExciteBecomesSqueezeExcite) {
  G b;
  b.g.add_input("x", {1, 16, 6, 7});
  std::string p = b.op(OpType::ReduceMean, "pool", {"x"}, {{"axes", std::vector<int64_t>{2, 3}}, {"keepdims", int64_t(0)}});
  std::string f = b.op(OpType::Gemm, "fc1", {p, b.w("fc1.w", {8, 16}), b.w("fc1.b", {8})}, {{"transB", int64_t(1)}});
  f = b.op(OpType::Relu, "relu", {f});
  // the second FC as MatMul + Add (Linear on a tensor torch does not see as 2-D)
  f = b.op(OpType::MatMul, "fc2", {f, b.w("fc2.w", {8, 16})});
  f = b.op(OpType::Add, "fc2.add", {b.w("fc2.b", {16}), f});
  f = b.op(OpType::HardSigmoid, "gate", {f}, {{"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  b.g.add_output(b.op(OpType::Mul, "scale", {"x", b.reshape("view", f, {1, 16, 1, 1})}));
  check_pass(b.g, normalize_equivalent_forms);
  ir::Graph g = pipeline(b.g);
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].op, OpType::SqueezeExcite);
}

// ECA as Conv2d (k x 1) over the pooled channels laid along H, sigmoid before the permute back
TEST(EquivalentForms, EcaWithConv2dBecomesEca) {
  G b;
  b.g.add_input("x", {1, 12, 5, 6});
  std::string p = b.op(OpType::ReduceMean, "pool", {"x"}, {{"axes", std::vector<int64_t>{2, 3}}, {"keepdims", int64_t(1)}});
  p = b.op(OpType::Transpose, "perm", {p}, {{"perm", std::vector<int64_t>{0, 3, 1, 2}}});
  std::string c = b.op(OpType::Conv, "conv", {p, b.w("conv.w", {1, 1, 3, 1})},
                       {{"pads", std::vector<int64_t>{1, 0, 1, 0}}, {"strides", std::vector<int64_t>{1, 1}}});
  c = b.op(OpType::Transpose, "back", {c}, {{"perm", std::vector<int64_t>{0, 2, 1, 3}}});
  b.g.add_output(b.op(OpType::Mul, "scale", {b.op(OpType::Sigmoid, "sig", {c}), "x"}));
  check_pass(b.g, normalize_equivalent_forms);
  ir::Graph g = pipeline(b.g);
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].op, OpType::Eca);
}

// softmax(q K^T * s) V with K, V by Linear on the tokens and ctx = MatMul(attn, V)
TEST(EquivalentForms, TokenLinearAttentionBecomesGlobalQueryAttention) {
  const int64_t d = 8, H = 4, W = 6, N = H * W;
  G b;
  b.g.add_input("geo", {1, d, H, W});
  b.g.add_input("q", {1, 1, d});
  std::string t = b.reshape("flat", "geo", {1, d, N});
  t = b.op(OpType::Transpose, "tokens", {t}, {{"perm", std::vector<int64_t>{0, 2, 1}}});  // 1,N,d
  auto linear = [&](const std::string& n) {
    return b.op(OpType::Add, n + ".add", {b.w(n + ".b", {d}), b.op(OpType::MatMul, n, {t, b.w(n + ".w", {d, d})})});
  };
  std::string k = linear("key"), v = linear("value");
  std::string kt = b.op(OpType::Transpose, "kt", {k}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
  std::string s = b.op(OpType::MatMul, "scores", {"q", kt});
  s = b.op(OpType::Div, "scale", {s, b.scalar("sqrt_d", std::sqrt(float(d)))});
  std::string a = b.op(OpType::Softmax, "softmax", {s}, {{"axis", int64_t(-1)}});
  b.g.add_output(b.op(OpType::MatMul, "ctx", {a, v}));  // 1,1,d
  check_pass(b.g, normalize_equivalent_forms);
  ir::Graph g = pipeline(b.g);
  EXPECT_EQ(count_op(g, OpType::GlobalQueryAttention), 1);
  EXPECT_EQ(count_op(g, OpType::Softmax) + count_op(g, OpType::MatMul), 0);
}

// scores as a column: softmax(bmm(K^T, q) * s, dim 1), ctx = bmm(V, attn)
TEST(EquivalentForms, ColumnScoresBecomeGlobalQueryAttention) {
  G b;
  b.g.add_input("q", {1, 8, 1});
  b.g.add_input("k", {1, 8, 12});
  b.g.add_input("v", {1, 8, 12});
  std::string kt = b.op(OpType::Transpose, "kt", {"k"}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
  std::string s = b.op(OpType::Mul, "scale", {b.op(OpType::MatMul, "scores", {kt, "q"}), b.scalar("c", 0.35f)});
  std::string a = b.op(OpType::Softmax, "softmax", {s}, {{"axis", int64_t(1)}});
  b.g.add_output(b.op(OpType::MatMul, "ctx", {"v", a}));
  check_pass(b.g, normalize_equivalent_forms);
  ir::Graph g = pipeline(b.g);
  EXPECT_EQ(count_op(g, OpType::GlobalQueryAttention), 1);
  EXPECT_EQ(count_op(g, OpType::Softmax) + count_op(g, OpType::MatMul) + count_op(g, OpType::Transpose), 0);
}

// the scale on K: MatMul(q, K * s) -> MatMul(q * s, K)
TEST(EquivalentForms, ScaleOnKeysMovesToTheQuery) {
  G b;
  b.g.add_input("q", {1, 1, 8});
  b.g.add_input("k", {1, 8, 10});
  std::string k = b.op(OpType::Mul, "ks", {"k", b.scalar("s", 0.35f)});
  std::string s = b.op(OpType::MatMul, "scores", {"q", k});
  b.g.add_output(b.op(OpType::Softmax, "softmax", {s}, {{"axis", int64_t(-1)}}));
  ir::Graph g = check_pass(b.g, normalize_equivalent_forms);
  for (const auto& nd : g.nodes)
    if (nd.op == OpType::MatMul) EXPECT_EQ(nd.inputs[1], "k");
}

// b + s*(a - b) and (a - b)*s + b -> GateBlend
TEST(EquivalentForms, LerpGateBecomesGateBlend) {
  for (int order = 0; order < 2; ++order) {
    G b;
    for (const char* n : {"a", "b", "z"}) b.g.add_input(n, {1, 4, 3, 3});
    std::string s = b.op(OpType::Sigmoid, "s", {"z"});
    std::string diff = b.op(OpType::Sub, "diff", {"a", "b"});
    std::string m = b.op(OpType::Mul, "m", order ? std::vector<std::string>{diff, s} : std::vector<std::string>{s, diff});
    b.g.add_output(b.op(OpType::Add, "blend", order ? std::vector<std::string>{m, "b"} : std::vector<std::string>{"b", m}));
    check_pass(b.g, normalize_equivalent_forms);
    ir::Graph g = pipeline(b.g);
    EXPECT_EQ(count_op(g, OpType::GateBlend), 1) << "order " << order;
    EXPECT_EQ(count_op(g, OpType::Sub), 0) << "order " << order;
  }
}

// x * y.expand_as(x): the frontend's Add of zeros goes where the Mul broadcasts y itself
TEST(EquivalentForms, ExpandBeforeABroadcastIsDropped) {
  G b;
  b.g.add_input("x", {1, 12, 5, 6});
  std::string p = b.op(OpType::GlobalAveragePool, "pool", {"x"});
  p = b.reshape("line", p, {1, 1, 12});
  std::string c = b.op(OpType::Conv, "conv", {p, b.w("conv.w", {1, 1, 3})}, {{"pads", std::vector<int64_t>{1, 1}}});
  std::string s = b.op(OpType::Sigmoid, "sig", {b.reshape("back", c, {1, 12, 1, 1})});
  std::string e = b.op(OpType::Add, "expand", {s, b.g.add_weight("zeros", Tensor({1, 12, 5, 6}, 0.f))});
  b.g.add_output(b.op(OpType::Mul, "scale", {"x", e}));
  check_pass(b.g, normalize_equivalent_forms);
  ir::Graph g = pipeline(b.g);
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].op, OpType::Eca);
  EXPECT_FALSE(g.is_weight("zeros"));
}

// What the rules leave alone: a query times transposed keys, a Gemm that feeds no activation, a
// multi-channel k x 1 conv.
TEST(EquivalentForms, LeavesOtherFormsAlone) {
  G b;
  b.g.add_input("q", {1, 1, 8});
  b.g.add_input("k", {1, 10, 8});
  b.g.add_input("x", {1, 4, 1, 1});
  b.g.add_input("y", {1, 2, 7, 1});
  std::string kt = b.op(OpType::Transpose, "kt", {"k"}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
  b.g.add_output(b.op(OpType::MatMul, "scores", {"q", kt}));
  std::string f = b.op(OpType::Gemm, "fc", {b.reshape("flat", "x", {1, 4}), b.w("fc.w", {3, 4}), b.w("fc.b", {3})},
                       {{"transB", int64_t(1)}});
  b.g.add_output(b.op(OpType::Mul, "fs", {f, b.scalar("c", 2.f)}));
  b.g.add_output(b.op(OpType::Conv, "ckx1", {"y", b.w("ck.w", {2, 2, 3, 1})}, {{"pads", std::vector<int64_t>{1, 0, 1, 0}}}));
  int n = 0;
  ir::Graph g = check_pass(b.g, normalize_equivalent_forms, &n);
  EXPECT_EQ(n, 0);
  EXPECT_EQ(count_op(g, OpType::Transpose), 1);
  EXPECT_EQ(count_op(g, OpType::Gemm), 1);
  EXPECT_EQ(count_op(g, OpType::Conv), 1);
}

}  // namespace
}  // namespace vilrt::testing
