// Each graph pass on targeted small graphs: the reference executor gives the same outputs before
// and after (FP32, 1e-5 relative), and the pass rewrote what it should.
#include <cmath>

#include "test_util.h"

namespace vilrt::testing {
namespace {

using namespace vilrt::compiler;

TEST(DeadCode, RemovesTrainingOnlyUnusedNodesAndWeights) {
  G b;
  b.g.add_input("x", {1, 4, 6, 6});
  std::string y = b.conv("c", "x", 4, 4, 3);
  b.g.add_output(b.op(OpType::Relu, "r", {y}));
  b.op(OpType::Sigmoid, "unused", {y});
  const std::string aux = b.conv("aux", y, 4, 1, 1);
  for (auto& n : b.g.nodes) if (n.name == "aux") n.training_only = true;
  b.g.training_outputs.push_back(aux);
  b.w("orphan", {3});
  int n = 0;
  ir::Graph g = check_pass(b.g, eliminate_dead_code, &n);
  EXPECT_EQ(g.nodes.size(), 2u);
  EXPECT_TRUE(g.training_outputs.empty());
  EXPECT_FALSE(g.is_weight("orphan"));
  EXPECT_FALSE(g.is_weight("aux.weight"));
  EXPECT_GE(n, 4);
}

TEST(Noops, RemovesIdentityAndDropoutIncludingAtTheOutput) {
  G b;
  b.g.add_input("x", {1, 4, 5, 5});
  std::string y = b.op(OpType::Identity, "id", {"x"});
  y = b.conv("c", y, 4, 4, 3);
  y = b.op(OpType::Dropout, "drop", {y}, {{"ratio", 0.2f}});
  y = b.op(OpType::Relu, "r", {y});
  b.g.add_output(b.op(OpType::Identity, "out", {y}));
  ir::Graph g = check_pass(b.g, eliminate_noops);
  EXPECT_EQ(count_op(g, OpType::Identity) + count_op(g, OpType::Dropout), 0);
  EXPECT_EQ(g.outputs[0], "out");
}

TEST(ConstantFolding, EvaluatesConstantSubgraphs) {
  G b;
  b.g.add_input("x", {1, 8});
  std::string w = b.reshape("wr", b.w("w_flat", {32}), {4, 8});
  std::string s = b.op(OpType::Add, "two", {b.scalar("one", 1.f), b.scalar("one_b", 1.f)});
  std::string y = b.g.add_node(OpType::Gemm, "fc", {"x", w}, {{"transB", int64_t(1)}});
  b.g.add_output(b.op(OpType::Mul, "scale", {y, s}));
  int n = 0;
  ir::Graph g = check_pass(b.g, fold_constants, &n);
  EXPECT_EQ(n, 2);
  EXPECT_EQ(count_op(g, OpType::Reshape), 0);
  EXPECT_EQ(count_op(g, OpType::Add), 0);
}

TEST(Cse, MergesDuplicateNodesAndWeights) {
  G b;
  b.g.add_input("x", {1, 4, 5, 5});
  std::string a = b.op(OpType::Relu, "r1", {"x"});
  std::string c = b.op(OpType::Relu, "r2", {"x"});
  std::string s1 = b.op(OpType::Mul, "m1", {a, b.scalar("k1", 0.5f)});
  std::string s2 = b.op(OpType::Mul, "m2", {c, b.scalar("k2", 0.5f)});
  b.g.add_output(b.op(OpType::Add, "sum", {s1, s2}));
  int n = 0;
  ir::Graph g = check_pass(b.g, eliminate_common_subexpressions, &n);
  EXPECT_EQ(count_op(g, OpType::Relu), 1);
  EXPECT_EQ(count_op(g, OpType::Mul), 1);
  EXPECT_EQ(n, 3);  // k2 == k1, r2 == r1, then m2 == m1
}

TEST(ReshapeChains, CollapsesChainsNoopsAndUnitTransposes) {
  G b;
  b.g.add_input("x", {1, 6, 4, 1});
  std::string y = b.reshape("a", "x", {1, 24});
  y = b.g.add_node(OpType::Flatten, "f", {y}, {{"axis", int64_t(1)}});
  y = b.reshape("b", y, {1, 6, 4});
  y = b.reshape("same", y, {0, 6, -1});
  y = b.g.add_node(OpType::Transpose, "t", {y}, {{"perm", std::vector<int64_t>{0, 1, 2}}});
  std::string z = b.reshape("z", b.op(OpType::Relu, "relu", {"x"}), {1, 6, 1, 4});
  z = b.g.add_node(OpType::Transpose, "t2", {z}, {{"perm", std::vector<int64_t>{0, 2, 1, 3}}});  // moves a size-1 dim
  b.g.add_output(b.op(OpType::Sigmoid, "s", {y}));
  b.g.add_output(z);
  ir::Graph g = check_pass(b.g, collapse_reshapes);
  EXPECT_EQ(count_op(g, OpType::Transpose), 0);
  EXPECT_EQ(count_op(g, OpType::Flatten), 0);
  EXPECT_EQ(count_op(g, OpType::Reshape), 2);  // x -> [1,6,4] and relu -> [1,1,6,4], one each
}

TEST(Canonicalize, HardSwishGeluAndLayerNorm) {
  G b;
  b.g.add_input("x", {1, 8, 3, 3});
  b.g.add_input("v", {2, 16});
  // x * HardSigmoid(x)
  std::string hs = b.op(OpType::HardSigmoid, "hsig", {"x"}, {{"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  b.g.add_output(b.op(OpType::Mul, "hswish", {"x", hs}));
  // 0.5 * x * (1 + erf(x / sqrt 2))
  std::string t = b.op(OpType::Div, "g.div", {"v", b.scalar("sqrt2", float(M_SQRT2))});
  t = b.op(OpType::Erf, "g.erf", {t});
  t = b.op(OpType::Add, "g.add", {t, b.scalar("one", 1.f)});
  t = b.op(OpType::Mul, "g.mul", {"v", t});
  std::string ge = b.op(OpType::Mul, "g.half", {t, b.scalar("half", 0.5f)});
  // LayerNorm over the last axis, written out
  const ir::Attrs ax{{"axes", std::vector<int64_t>{-1}}, {"keepdims", int64_t(1)}};
  std::string mean = b.op(OpType::ReduceMean, "ln.mean", {ge}, ax);
  std::string d = b.op(OpType::Sub, "ln.sub", {ge, mean});
  std::string var = b.op(OpType::ReduceMean, "ln.var", {b.op(OpType::Pow, "ln.pow", {d, b.scalar("two", 2.f)})}, ax);
  std::string den = b.op(OpType::Sqrt, "ln.sqrt", {b.op(OpType::Add, "ln.eps", {var, b.scalar("eps", 1e-5f)})});
  std::string nrm = b.op(OpType::Div, "ln.div", {d, den});
  nrm = b.op(OpType::Mul, "ln.scale", {nrm, b.w("ln.gamma", {16}, 0.5f, 1.5f)});
  b.g.add_output(b.op(OpType::Add, "ln.shift", {nrm, b.w("ln.beta", {16})}));
  ir::Graph g = check_pass(b.g, canonicalize_ops);
  EXPECT_EQ(count_op(g, OpType::HardSwish), 1);
  EXPECT_EQ(count_op(g, OpType::Gelu), 1);
  EXPECT_EQ(count_op(g, OpType::LayerNorm), 1);
  EXPECT_EQ(count_op(g, OpType::Erf) + count_op(g, OpType::Sqrt) + count_op(g, OpType::ReduceMean) + count_op(g, OpType::Mul), 0);
  for (const auto& n : g.nodes)
    if (n.op == OpType::LayerNorm) EXPECT_EQ(n.inputs.size(), 3u);
}

TEST(Canonicalize, GammaAndBetaAfterAnExistingLayerNorm) {
  G b;
  b.g.add_input("x", {2, 3, 8});
  b.g.add_input("y", {2, 3, 8});
  const ir::Attrs ln{{"axis", int64_t(-1)}, {"epsilon", 1e-5f}};
  // LayerNorm(x) * gamma + beta -> LayerNorm(x, gamma, beta)
  std::string t = b.g.add_node(OpType::LayerNorm, "ln1", {"x"}, ln);
  t = b.op(OpType::Mul, "ln1.scale", {b.w("ln1.gamma", {8}, 0.5f, 1.5f), t});
  b.g.add_output(b.op(OpType::Add, "ln1.shift", {t, b.w("ln1.beta", {8})}));
  // LayerNorm(y) + beta -> LayerNorm(y, ones, beta)
  t = b.g.add_node(OpType::LayerNorm, "ln2", {"y"}, ln);
  b.g.add_output(b.op(OpType::Add, "ln2.shift", {t, b.w("ln2.beta", {8})}));
  // a gamma that is not shaped like the normalised dims stays a Mul
  t = b.g.add_node(OpType::LayerNorm, "ln3", {"y"}, ln);
  b.g.add_output(b.op(OpType::Mul, "ln3.scale", {t, b.w("ln3.gamma", {3, 8})}));
  int n = 0;
  ir::Graph g = check_pass(b.g, canonicalize_ops, &n);
  EXPECT_EQ(n, 3);
  EXPECT_EQ(count_op(g, OpType::LayerNorm), 3);
  EXPECT_EQ(count_op(g, OpType::Add), 0);
  EXPECT_EQ(count_op(g, OpType::Mul), 1);
  for (const auto& nd : g.nodes) {
    if (nd.name == "ln1.shift") EXPECT_EQ(nd.inputs, (std::vector<std::string>{"x", "ln1.gamma", "ln1.beta"}));
    if (nd.name == "ln2.shift") {
      ASSERT_EQ(nd.inputs.size(), 3u);
      EXPECT_EQ(g.weights.at(nd.inputs[1]).data, std::vector<float>(8, 1.f));
    }
  }
}

TEST(BatchNormFolding, PrecedingConvGemmFollowingConvAndStandalone) {
  G b;
  b.g.add_input("x", {1, 6, 7, 7});
  b.g.add_input("v", {2, 5});
  // conv -> BN (grouped, no bias)
  std::string y = b.bn("bn1", b.conv("c1", "x", 6, 6, 3, 1, 3, false), 6);
  // BN on a graph input -> following 1x1 conv (grouped)
  std::string z = b.conv("c2", b.bn("bn2", "x", 6), 6, 4, 1, 1, 2);
  // standalone BN after an Add
  std::string s = b.bn("bn3", b.op(OpType::Add, "add", {y, "x"}), 6);
  b.g.add_output(s);
  b.g.add_output(z);
  // Gemm -> BN
  std::string q = b.g.add_node(OpType::Gemm, "fc", {"v", b.w("fc.w", {3, 5}), b.w("fc.b", {3})}, {{"transB", int64_t(1)}});
  b.g.add_output(b.bn("bn4", q, 3));
  int n = 0;
  ir::Graph g = check_pass(b.g, fold_batchnorm, &n);
  EXPECT_EQ(n, 4);
  EXPECT_EQ(count_op(g, OpType::BatchNorm), 0);
}

TEST(BatchNormFolding, NoFoldWhenConvOutputIsShared) {
  G b;
  b.g.add_input("x", {1, 4, 5, 5});
  std::string c = b.conv("c", "x", 4, 4, 3);
  b.g.add_output(b.bn("bn", c, 4));
  b.g.add_output(b.op(OpType::Relu, "r", {c}));
  ir::Graph g = check_pass(b.g, fold_batchnorm);
  EXPECT_EQ(count_op(g, OpType::BatchNorm), 0);  // became a depthwise affine
  EXPECT_EQ(count_op(g, OpType::Conv), 2);
}

// torchvision SqueezeExcitation as the LiteViLNet builder writes it
std::string se_block(G& b, const std::string& m, const std::string& x, int64_t c, int64_t sq) {
  std::string s = b.op(OpType::GlobalAveragePool, m + ".avgpool", {x});
  s = b.conv(m + ".fc1", s, c, sq, 1);
  s = b.op(OpType::Relu, m + ".activation", {s});
  s = b.conv(m + ".fc2", s, sq, c, 1);
  s = b.op(OpType::HardSigmoid, m + ".scale_activation", {s}, {{"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  return b.op(OpType::Mul, m + ".scale", {s, x});
}

TEST(SqueezeExcite, FusesTheBlock) {
  G b;
  b.g.add_input("x", {1, 16, 5, 7});
  b.g.add_output(se_block(b, "se", b.conv("pre", "x", 16, 16, 3), 16, 8));
  ir::Graph g = check_pass(b.g, fuse_squeeze_excite);
  EXPECT_EQ(count_op(g, OpType::SqueezeExcite), 1);
  EXPECT_EQ(g.nodes.size(), 2u);
}

std::string eca_block(G& b, const std::string& m, const std::string& x, int64_t d, int64_t k) {
  std::string y = b.op(OpType::GlobalAveragePool, m + ".gap", {x});
  y = b.reshape(m + ".to1d", y, {1, 1, d});
  y = b.g.add_node(OpType::Conv, m + ".conv", {y, b.w(m + ".conv.weight", {1, 1, k})},
                   {{"strides", std::vector<int64_t>{1}}, {"pads", std::vector<int64_t>{(k - 1) / 2, (k - 1) / 2}}});
  y = b.op(OpType::Sigmoid, m + ".sigmoid", {y});
  y = b.reshape(m + ".to2d", y, {1, d, 1, 1});
  return b.op(OpType::Mul, m + ".scale", {x, y});
}

TEST(Eca, FusesTheBlock) {
  G b;
  b.g.add_input("x", {1, 12, 6, 5});
  b.g.add_output(eca_block(b, "eca", "x", 12, 3));
  ir::Graph g = check_pass(b.g, fuse_eca);
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].op, OpType::Eca);
  EXPECT_EQ(g.nodes[0].name, "eca");
}

std::string ca_block(G& b, const std::string& m, const std::string& x, int64_t d, int64_t h, int64_t w, bool with_bn) {
  const int64_t mip = std::max<int64_t>(8, d / 16);
  std::string xh = b.op(OpType::ReduceMean, m + ".pool_h", {x}, {{"axes", std::vector<int64_t>{3}}, {"keepdims", int64_t(1)}});
  std::string xw = b.op(OpType::ReduceMean, m + ".pool_w", {x}, {{"axes", std::vector<int64_t>{2}}, {"keepdims", int64_t(1)}});
  xw = b.reshape(m + ".pool_w_t", xw, {1, d, w, 1});
  std::string y = b.op(OpType::Concat, m + ".cat", {xh, xw}, {{"axis", int64_t(2)}});
  y = b.conv(m + ".conv1", y, d, mip, 1);
  if (with_bn) y = b.bn(m + ".bn1", y, mip);
  y = b.op(OpType::HardSwish, m + ".act", {y});
  std::string yh = b.op(OpType::Slice, m + ".split_h", {y},
                        {{"starts", std::vector<int64_t>{0}}, {"ends", std::vector<int64_t>{h}}, {"axes", std::vector<int64_t>{2}}});
  std::string yw = b.op(OpType::Slice, m + ".split_w", {y},
                        {{"starts", std::vector<int64_t>{h}}, {"ends", std::vector<int64_t>{h + w}}, {"axes", std::vector<int64_t>{2}}});
  yw = b.reshape(m + ".split_w_t", yw, {1, mip, 1, w});
  std::string ah = b.op(OpType::Sigmoid, m + ".sigmoid_h", {b.conv(m + ".conv_h", yh, mip, d, 1)});
  std::string aw = b.op(OpType::Sigmoid, m + ".sigmoid_w", {b.conv(m + ".conv_w", yw, mip, d, 1)});
  std::string o = b.op(OpType::Mul, m + ".scale_w", {x, aw});
  return b.op(OpType::Mul, m + ".scale_h", {o, ah});
}

TEST(CoordAttention, FusesTheBlockAfterBatchNormFolding) {
  G b;
  b.g.add_input("x", {1, 12, 6, 9});
  b.g.add_output(ca_block(b, "ca", "x", 12, 6, 9, true));
  ir::Graph g = check_pass(b.g, fold_batchnorm);
  g = check_pass(g, fuse_coord_attention);
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].op, OpType::CoordAttention);
  // and the whole chain against the original graph
  const auto in = random_inputs(b.g);
  ir::Graph orig = b.g;
  ir::verify(orig);
  EXPECT_LE(rel_diff(run_ref(g, in).at(g.outputs[0]), run_ref(orig, in).at(orig.outputs[0])), 1e-5);
}

std::string cma_block(G& b, const std::string& m, const std::string& r, const std::string& gt, int64_t d, int64_t n) {
  std::string q = b.op(OpType::GlobalAveragePool, m + ".gap", {r});
  q = b.reshape(m + ".q_flat", q, {1, d});
  q = b.g.add_node(OpType::Gemm, m + ".wq", {q, b.w(m + ".wq.weight", {d, d}), b.w(m + ".wq.bias", {d})}, {{"transB", int64_t(1)}});
  q = b.op(OpType::Mul, m + ".q_scale", {q, b.scalar(m + ".scale", float(1.0 / std::sqrt(double(d))))});
  std::string k = b.reshape(m + ".k_flat", b.conv(m + ".wk", gt, d, d, 1), {1, d, n});
  std::string v = b.reshape(m + ".v_flat", b.conv(m + ".wv", gt, d, d, 1), {1, d, n});
  std::string s = b.op(OpType::MatMul, m + ".scores", {b.reshape(m + ".q_row", q, {1, 1, d}), k});
  std::string a = b.op(OpType::Softmax, m + ".softmax", {s}, {{"axis", int64_t(-1)}});
  std::string c = b.op(OpType::MatMul, m + ".context", {v, b.reshape(m + ".alpha_col", a, {1, n, 1})});
  c = b.reshape(m + ".context_flat", c, {1, d});
  c = b.g.add_node(OpType::Gemm, m + ".wo", {c, b.w(m + ".wo.weight", {d, d}), b.w(m + ".wo.bias", {d})}, {{"transB", int64_t(1)}});
  c = b.g.add_node(OpType::LayerNorm, m + ".norm", {c, b.w(m + ".norm.weight", {d}, 0.5f, 1.5f), b.w(m + ".norm.bias", {d})},
                   {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}});
  return b.op(OpType::Add, m + ".residual", {r, b.reshape(m + ".expand", c, {1, d, 1, 1})});
}

TEST(GlobalQueryAttention, FusesOneQueryAttention) {
  G b;
  b.g.add_input("r", {1, 8, 6, 10});
  b.g.add_input("geo", {1, 8, 6, 10});
  b.g.add_output(cma_block(b, "cma", "r", "geo", 8, 60));
  ir::Graph g = check_pass(b.g, fuse_global_query_attention);
  EXPECT_EQ(count_op(g, OpType::GlobalQueryAttention), 1);
  EXPECT_EQ(count_op(g, OpType::MatMul) + count_op(g, OpType::Softmax), 0);
  for (const auto& n : g.nodes)
    if (n.op == OpType::GlobalQueryAttention) {
      EXPECT_EQ(g.shape_of(n.inputs[1]), (Shape{1, 8, 6, 10}));  // K read straight from the conv
      EXPECT_NEAR(n.attr_float("scale", 0), 1.0 / std::sqrt(8.0), 1e-6);
    }
}

std::string gate_part(G& b, const std::string& m, const std::string& r, const std::string& gt, const std::string& cross, int64_t d) {
  std::string gate = b.op(OpType::Concat, m + ".gate_in", {r, gt}, {{"axis", int64_t(1)}});
  gate = b.bn(m + ".gate.1", b.conv(m + ".gate.0", gate, 2 * d, d, 1, 1, 1, false), d);
  gate = b.op(OpType::Sigmoid, m + ".gate_sigmoid", {gate});
  std::string a = b.op(OpType::Mul, m + ".blend_rgb", {gate, r});
  std::string inv = b.op(OpType::Sub, m + ".gate_inv", {b.scalar(m + ".one", 1.f), gate});
  std::string bl = b.op(OpType::Mul, m + ".blend_geo", {inv, gt});
  std::string blend = b.op(OpType::Add, m + ".blend", {a, bl});
  return b.op(OpType::Add, m + ".fuse_in", {blend, cross});
}

TEST(GateBlend, FusesTheBlend) {
  G b;
  b.g.add_input("r", {1, 8, 4, 6});
  b.g.add_input("geo", {1, 8, 4, 6});
  b.g.add_input("cross", {1, 8, 4, 6});
  b.g.add_output(gate_part(b, "m", "r", "geo", "cross", 8));
  ir::Graph g = check_pass(b.g, fuse_gate_blend);
  EXPECT_EQ(count_op(g, OpType::GateBlend), 1);
  EXPECT_EQ(count_op(g, OpType::Sub) + count_op(g, OpType::Mul), 0);
}

TEST(ConvEpilogue, ActivationsResidualAndGateBlend) {
  G b;
  b.g.add_input("x", {1, 8, 6, 6});
  std::string y = b.op(OpType::Relu, "r1", {b.conv("c1", "x", 8, 8, 3)});
  y = b.op(OpType::HardSigmoid, "hs", {b.conv("c2", y, 8, 8, 1)}, {{"alpha", 0.25f}, {"beta", 0.4f}});
  y = b.op(OpType::Gelu, "ge", {b.conv("c3", y, 8, 8, 3, 1, 8)});
  y = b.op(OpType::Add, "res", {"x", b.conv("c4", y, 8, 8, 1)});  // residual, conv has no activation
  std::string s = b.op(OpType::Sigmoid, "sg", {b.conv("gate", y, 8, 8, 1)});
  std::string blend = b.g.add_node(OpType::GateBlend, "blend", {s, y, "x"});
  std::string out = b.op(OpType::Add, "plus", {blend, y});
  out = b.op(OpType::HardSwish, "hsw", {b.conv("c5", out, 8, 8, 3)});
  std::string shared = b.conv("c6", out, 8, 8, 3);  // read twice: no fusion
  b.g.add_output(b.op(OpType::Relu, "r6", {shared}));
  b.g.add_output(b.op(OpType::Sigmoid, "s6", {shared}));
  ir::Graph g = check_pass(b.g, fuse_conv_epilogue);
  EXPECT_EQ(count_op(g, OpType::Conv), 0);
  EXPECT_EQ(count_op(g, OpType::FusedConv), 7);
  EXPECT_EQ(count_op(g, OpType::Add) + count_op(g, OpType::GateBlend) + count_op(g, OpType::HardSwish) +
                count_op(g, OpType::Gelu) + count_op(g, OpType::HardSigmoid),
            0);
  EXPECT_EQ(count_op(g, OpType::Relu) + count_op(g, OpType::Sigmoid), 2);  // only c6's two readers stay
  for (const auto& n : g.nodes)
    if (n.name == "gate") {
      EXPECT_EQ(n.attr_string("activation"), "sigmoid");
      EXPECT_TRUE(n.has_input(3) && n.has_input(4) && n.has_input(5));
    }
}

// A MSFM-shaped block through the whole default pipeline.
TEST(Pipeline, MsfmBlockFusesToDedicatedOps) {
  G b;
  const int64_t d = 8, h = 4, w = 6;
  b.g.add_input("rgb", {1, 16, h, w});
  b.g.add_input("geo", {1, 16, h, w});
  std::string r = b.conv("reduce.rgb", "rgb", 16, d, 1);
  std::string gt = b.conv("reduce.geo", "geo", 16, d, 1);
  r = b.op(OpType::Relu, "rgb_conv.2", {b.bn("rgb_conv.1", b.conv("rgb_conv.0", r, d, d, 3, 1, 1, false), d)});
  gt = b.op(OpType::Relu, "geo_conv.2", {b.bn("geo_conv.1", b.conv("geo_conv.0", gt, d, d, 3, 1, 1, false), d)});
  r = eca_block(b, "eca", r, d, 3);
  gt = ca_block(b, "ca", gt, d, h, w, true);
  std::string cross = cma_block(b, "cma", r, gt, d, h * w);
  std::string y = gate_part(b, "m", r, gt, cross, d);
  y = b.op(OpType::Relu, "fuse.2", {b.bn("fuse.1", b.conv("fuse.0", y, d, 16, 3, 1, 1, false), 16)});
  b.g.add_output(y);
  ir::Graph g = b.g;
  ir::verify(g);
  PassContext ctx;
  auto stats = run_passes(g, ctx, default_pipeline());
  const auto in = random_inputs(b.g);
  EXPECT_LE(rel_diff(run_ref(g, in).at("fuse.2"), run_ref(b.g, in).at("fuse.2")), 1e-5);
  EXPECT_EQ(count_op(g, OpType::Eca), 1);
  EXPECT_EQ(count_op(g, OpType::CoordAttention), 1);
  EXPECT_EQ(count_op(g, OpType::GlobalQueryAttention), 1);
  EXPECT_EQ(count_op(g, OpType::BatchNorm) + count_op(g, OpType::Relu) + count_op(g, OpType::Sigmoid) +
                count_op(g, OpType::GateBlend),
            0);
  EXPECT_FALSE(ctx.log.empty());
  for (const auto& n : g.nodes)
    if (n.name == "m.gate.0") EXPECT_TRUE(n.has_input(3) && n.has_input(5));  // blend + residual in the gate conv
}

}  // namespace
}  // namespace vilrt::testing
