// Small graphs for the plan tests and the fuzz seed corpus: each compiles to a plan of a few kernels
// that runs in well under a millisecond, together covering most kernel kinds (conv kinds with
// epilogues, attention: LayerNorm / MatMul / Softmax / Transpose, data movement: Concat / Slice /
// Resize, reductions). Deterministic (seeded weights).
#pragma once

#include "../compiler/test_util.h"

namespace vilrt::testing {

// conv 3x3 -> BatchNorm -> Relu, depthwise conv, residual Add.
inline ir::Graph seed_conv_relu() {
  G b;
  b.g.name = "conv_relu";
  b.g.add_input("x", {1, 3, 8, 8});
  const std::string y = b.op(OpType::Relu, "r", {b.bn("bn", b.conv("c1", "x", 3, 8, 3, 2, 1, false), 8)});
  const std::string z = b.conv("c2", y, 8, 8, 3, 1, 8);
  b.g.add_output(b.op(OpType::Add, "res", {y, z}));
  ir::verify(b.g);
  return b.g;
}

// One self-attention block over 16 tokens of 8 channels: LayerNorm, Q/K/V MatMuls, Softmax, Gelu MLP.
inline ir::Graph seed_attention() {
  G b;
  b.g.name = "attention";
  b.g.add_input("x", {1, 8, 4, 4});
  const std::string t = b.op(OpType::Transpose, "tok", {b.reshape("flat", "x", {1, 8, 16})}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
  const std::string n = b.op(OpType::LayerNorm, "ln", {t, b.w("ln.g", {8}), b.w("ln.b", {8})}, {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}});
  const std::string q = b.op(OpType::MatMul, "q", {n, b.w("wq", {8, 8})});
  const std::string k = b.op(OpType::MatMul, "k", {n, b.w("wk", {8, 8})});
  const std::string v = b.op(OpType::MatMul, "v", {n, b.w("wv", {8, 8})});
  const std::string kt = b.op(OpType::Transpose, "kt", {k}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
  const std::string s = b.op(OpType::Mul, "scale", {b.op(OpType::MatMul, "qk", {q, kt}), b.scalar("s", 0.35f)});
  const std::string a = b.op(OpType::MatMul, "av", {b.op(OpType::Softmax, "sm", {s}, {{"axis", int64_t(-1)}}), v});
  const std::string r = b.op(OpType::Add, "res", {t, a});
  const std::string m = b.op(OpType::Gelu, "gelu", {b.op(OpType::MatMul, "fc1", {r, b.w("w1", {8, 16})})});
  b.g.add_output(b.op(OpType::Add, "out", {r, b.op(OpType::MatMul, "fc2", {m, b.w("w2", {16, 8})})}));
  ir::verify(b.g);
  return b.g;
}

// Data movement and reductions: Concat, Slice, Resize, GlobalAveragePool gate, ReduceMean, HardSwish.
inline ir::Graph seed_data_movement() {
  G b;
  b.g.name = "data_movement";
  b.g.add_input("x", {1, 4, 8, 8});
  const std::string a = b.op(OpType::HardSwish, "hs", {b.conv("ca", "x", 4, 4, 1)});
  const std::string c = b.op(OpType::Concat, "cat", {a, b.conv("cb", "x", 4, 4, 3)}, {{"axis", int64_t(1)}});
  const std::string sl = b.op(OpType::Slice, "sl", {c}, {{"starts", std::vector<int64_t>{0, 0}}, {"ends", std::vector<int64_t>{4, 6}},
                                                        {"axes", std::vector<int64_t>{2, 3}}});
  const std::string up = b.op(OpType::Resize, "up", {sl}, {{"mode", std::string("linear")}, {"scales", std::vector<float>{1, 1, 2, 2}}});
  const std::string gate = b.op(OpType::Sigmoid, "gate", {b.op(OpType::GlobalAveragePool, "gap", {up})});
  const std::string g = b.op(OpType::Mul, "scale", {up, gate});
  b.g.add_output(b.op(OpType::ReduceMean, "mean", {g}, {{"axes", std::vector<int64_t>{1}}, {"keepdims", int64_t(1)}}));
  ir::verify(b.g);
  return b.g;
}

}  // namespace vilrt::testing
