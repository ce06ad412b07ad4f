// Equivalent forms -> one canonical form, before the pattern matchers run: whoever wrote the model
// and whichever exporter produced it, a block reaches canonicalize and the block fusions written the
// way models/python/litevilnet.py writes it. Each rule is a local rewrite that keeps what the graph
// computes (exact up to FP32 reassociation; no constant is compared here, so kPatternTolerance is
// not involved except where a rule reads a constant the matchers later compare):
//   constant-first   Add/Mul(weight, x) -> Add/Mul(x, weight)
//   div-const        Div(x, scalar c) -> Mul(x, 1/c);  Mul(x, Div(1, y)) -> Div(x, y)
//   scalar-merge     Mul(Mul(x, c1), c2) -> Mul(x, c1*c2)
//   mean-keepdims    ReduceMean(keepdims 0) -> Reshape(ReduceMean(keepdims 1));
//                    ReduceMean(4-D, axes {2,3}, keepdims 1) -> GlobalAveragePool
//   reshape-sink     U(Reshape(x)) -> Reshape(U(x)) for an element-wise unary U (or * / by a scalar)
//   transpose-pair   Transpose(Transpose(x)) composing to the identity -> x
//   linear-gemm      MatMul(x 2-D, W) + b -> Gemm(x, W^T, b; transB)
//   pooled-fc-conv   Gemm(Flatten(p (B,C,1,1))) feeding an activation -> Reshape(Conv1x1(p))
//   token-fc-conv    MatMul(Transpose(Flatten(x (B,C,H,W))), W) + b -> Transpose(Flatten(Conv1x1(x)))
//   rowvec-matmul    MatMul(a (B,1,N), Transpose(v (B,d,N))) -> Reshape(MatMul(v, Reshape(a (B,N,1))))
//                    when a is a softmax row (attention weights times V^T)
//   column-scores    MatMul(Transpose(K (B,d,N)), q (B,d,1)) -> Reshape(MatMul(Reshape(q (B,1,d)), K));
//                    Softmax(axis 1) of (B,N,1) -> Reshape(Softmax(axis 2) of (B,1,N))
//   scale-to-query   MatMul(a, b) * c and MatMul(a, Mul(b, c)) -> MatMul(Mul(a, c), b)
//   conv-kx1-1d      Conv2d (k x 1 or 1 x k, one channel, no bias) on (B,1,L,1) -> Conv1d over L
//   gate-lerp        b + s*(a - b) -> s*a + (1 - s)*b
//   broadcast-noop   Add(y, zeros) (an ONNX Expand of data) read only by element-wise ops whose other
//                    operand has the broadcast shape -> those ops read y
// Thread-safety: none (mutates the graph). Failure: none beyond the pass manager's verification.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

bool is_reshape(const Node* n) { return n && (n->op == OpType::Reshape || n->op == OpType::Flatten); }

bool is_pointwise_unary(OpType op) {
  switch (op) {
    case OpType::Relu: case OpType::Sigmoid: case OpType::HardSigmoid: case OpType::HardSwish:
    case OpType::Gelu: case OpType::Erf: case OpType::SiLU: case OpType::Sqrt:
      return true;
    default:
      return false;
  }
}

bool is_activation(OpType op) {
  return op == OpType::Relu || op == OpType::Sigmoid || op == OpType::HardSigmoid || op == OpType::HardSwish;
}

// One round: every rule tries each node once; nodes a rewrite touched are left alone until the next
// round (fixpoint() sweeps, re-sorts and re-infers shapes between rounds).
class Round {
 public:
  Round(ir::Graph& g, PassContext& ctx) : g_(g), ix_(g), ctx_(ctx), touched_(g.nodes.size(), false) {}

  int run() {
    for (size_t i = 0; i < g_.nodes.size(); ++i) {
      if (touched_[i] || g_.nodes[i].training_only) continue;
      const bool hit = constant_first(i) || div_const(i) || scalar_merge(i) || mean_keepdims(i) || reshape_sink(i) ||
                       transpose_pair(i) || linear_gemm(i) || pooled_fc_conv(i) || token_fc_conv(i) || rowvec_matmul(i) ||
                       column_scores(i) || column_softmax(i) || scale_to_query(i) || conv_kx1_1d(i) || gate_lerp(i) ||
                       broadcast_noop(i);
      if (hit) ++n_;
    }
    for (auto& nd : added_) g_.nodes.push_back(std::move(nd));
    return n_;
  }

 private:
  ir::Graph& g_;
  Index ix_;
  PassContext& ctx_;
  std::vector<bool> touched_;
  std::vector<Node> added_;
  int n_ = 0;

  Node& node(size_t i) { return g_.nodes[i]; }
  const Shape& shape(const std::string& t) const { return g_.shape_of(t); }
  // The untouched, inference node producing t (optionally of op `op`), else -1.
  int64_t prod(const std::string& t, OpType op) const {
    const int64_t p = ix_.prod_index(t);
    if (p < 0 || touched_[size_t(p)] || g_.nodes[size_t(p)].training_only || g_.nodes[size_t(p)].op != op) return -1;
    return p;
  }
  int64_t prod_reshape(const std::string& t) const {
    const int64_t p = ix_.prod_index(t);
    if (p < 0 || touched_[size_t(p)] || !is_reshape(&g_.nodes[size_t(p)])) return -1;
    return p;
  }
  void touch(std::initializer_list<int64_t> ids) {
    for (int64_t i : ids)
      if (i >= 0) touched_[size_t(i)] = true;
  }
  bool scalar(const std::string& t, float* v) const { return scalar_weight(g_, t, v); }
  std::string tensor(const std::string& base) {
    std::string n = base;
    for (int k = 1; ix_.producer.count(n) || g_.is_weight(n) || g_.values.count(n) || fresh_names_.count(n); ++k)
      n = fmt::format("{}#{}", base, k);
    fresh_names_.insert(n);
    return n;
  }
  std::string node_name(const std::string& base) {
    std::string n = fresh_node_name(g_, base);
    for (int k = 1; fresh_nodes_.count(n); ++k) n = fresh_node_name(g_, fmt::format("{}_{}", base, k));
    fresh_nodes_.insert(n);
    return n;
  }
  std::string weight(const std::string& base, Tensor t) { return g_.add_weight(fresh_weight(g_, base), std::move(t)); }
  // Appends a node (placed by the topological sort after the round); returns its output.
  std::string emit(OpType op, const std::string& name_base, std::vector<std::string> inputs, ir::Attrs attrs) {
    Node nd;
    nd.name = node_name(name_base);
    nd.op = op;
    nd.inputs = std::move(inputs);
    nd.attrs = std::move(attrs);
    nd.outputs = {tensor(nd.name)};
    added_.push_back(std::move(nd));
    return added_.back().outputs[0];
  }
  void note(const std::string& rule, const std::string& what) { ctx_.note(fmt::format("{}: {}", rule, what)); }

  // Add/Mul(weight, x) -> Add/Mul(x, weight)
  bool constant_first(size_t i) {
    Node& n = node(i);
    if ((n.op != OpType::Add && n.op != OpType::Mul) || n.inputs.size() != 2) return false;
    if (!g_.is_weight(n.inputs[0]) || g_.is_weight(n.inputs[1])) return false;
    std::swap(n.inputs[0], n.inputs[1]);
    note("constant-first", fmt::format("{} '{}' reads its weight second", ir::op_name(n.op), n.name));
    touch({int64_t(i)});
    return true;
  }

  // Div(x, c) -> Mul(x, 1/c); Mul(x, Div(1, y)) -> Div(x, y)
  bool div_const(size_t i) {
    Node& n = node(i);
    float c;
    if (n.op == OpType::Div && scalar(n.inputs[1], &c) && c != 0.f && !g_.is_weight(n.inputs[0])) {
      n.op = OpType::Mul;
      n.inputs[1] = weight(n.name + ".reciprocal", Tensor(shape(n.inputs[1]), 1.f / c));
      note("div-const", fmt::format("Div '{}' by {:g} is a Mul by its reciprocal", n.name, c));
      touch({int64_t(i)});
      return true;
    }
    if (n.op != OpType::Mul || n.inputs.size() != 2) return false;
    for (size_t s = 0; s < 2; ++s) {
      const int64_t d = prod(n.inputs[s], OpType::Div);
      float one;
      if (d < 0 || !ix_.single_use(n.inputs[s]) || !scalar(node(size_t(d)).inputs[0], &one) || one != 1.f) continue;
      if (shape(n.outputs[0]) != shape(n.inputs[1 - s])) continue;  // the broadcast stays the numerator's
      const std::string x = n.inputs[1 - s], y = node(size_t(d)).inputs[1];
      n.op = OpType::Div;
      n.inputs = {x, y};
      note("div-const", fmt::format("Mul '{}' by Div(1, y) '{}' is a Div by y", n.name, node(size_t(d)).name));
      touch({int64_t(i), d});
      return true;
    }
    return false;
  }

  // Mul(Mul(x, c1), c2) -> Mul(x, c1*c2)
  bool scalar_merge(size_t i) {
    Node& n = node(i);
    float c2, c1;
    if (n.op != OpType::Mul || !scalar(n.inputs[1], &c2)) return false;
    const int64_t p = prod(n.inputs[0], OpType::Mul);
    if (p < 0 || !ix_.single_use(n.inputs[0]) || !scalar(node(size_t(p)).inputs[1], &c1)) return false;
    const Shape ws = numel(shape(n.inputs[1])) >= numel(shape(node(size_t(p)).inputs[1])) ? shape(n.inputs[1]) : shape(node(size_t(p)).inputs[1]);
    n.inputs = {node(size_t(p)).inputs[0], weight(n.name + ".scale", Tensor(ws, c1 * c2))};
    note("scalar-merge", fmt::format("Mul '{}' of Mul '{}': one scale {:g}", n.name, node(size_t(p)).name, c1 * c2));
    touch({int64_t(i), p});
    return true;
  }

  // ReduceMean(keepdims 0) -> Reshape(ReduceMean(keepdims 1)); 4-D spatial mean -> GlobalAveragePool
  bool mean_keepdims(size_t i) {
    Node& n = node(i);
    if (n.op != OpType::ReduceMean) return false;
    const int64_t rank = int64_t(shape(n.inputs[0]).size());
    std::vector<int64_t> axes = n.attr_ints("axes");
    if (axes.empty()) { axes.resize(size_t(rank)); std::iota(axes.begin(), axes.end(), 0); }
    for (auto& a : axes) a = a < 0 ? a + rank : a;
    std::sort(axes.begin(), axes.end());
    if (n.attr_int("keepdims", 1) == 0) {
      const std::string out = n.outputs[0];
      const Shape os = shape(out);
      n.attrs = {{"axes", axes}, {"keepdims", int64_t(1)}};
      n.outputs[0] = tensor(out + ".keep");
      Node r;
      r.name = node_name(n.name + ".squeeze");
      r.op = OpType::Reshape;
      r.inputs = {n.outputs[0]};
      r.attrs = {{"shape", os}};
      r.outputs = {out};
      added_.push_back(std::move(r));
      note("mean-keepdims", fmt::format("ReduceMean '{}' keeps its dims, then a Reshape", n.name));
      touch({int64_t(i)});
      return true;
    }
    if (rank == 4 && axes == std::vector<int64_t>{2, 3}) {
      n.op = OpType::GlobalAveragePool;
      n.attrs.clear();
      note("mean-keepdims", fmt::format("ReduceMean '{}' over H, W is a GlobalAveragePool", n.name));
      touch({int64_t(i)});
      return true;
    }
    return false;
  }

  // U(Reshape(x)) -> Reshape(U(x)): the reshape moves towards its consumers
  bool reshape_sink(size_t i) {
    Node& u = node(i);
    float c;
    const bool unary = is_pointwise_unary(u.op) && u.inputs.size() == 1;
    const bool scaled = (u.op == OpType::Mul || u.op == OpType::Div) && u.inputs.size() == 2 && scalar(u.inputs[1], &c);
    if (!unary && !scaled) return false;
    const int64_t r = prod_reshape(u.inputs[0]);
    if (r < 0 || !ix_.single_use(u.inputs[0])) return false;
    if (shape(u.outputs[0]) != shape(u.inputs[0])) return false;  // a scalar broadcast keeps the shape
    Node& rs = node(size_t(r));
    const std::string x = rs.inputs[0], mid = u.inputs[0], out = u.outputs[0];
    // U reads x and writes `mid`; the reshape reads `mid` and writes U's old output.
    u.inputs[0] = x;
    u.outputs[0] = mid;
    rs.inputs[0] = mid;
    rs.outputs[0] = out;
    if (rs.op == OpType::Flatten) { rs.op = OpType::Reshape; rs.attrs = {{"shape", shape(out)}}; }
    note("reshape-sink", fmt::format("{} '{}' now before the reshape '{}'", ir::op_name(u.op), u.name, rs.name));
    touch({int64_t(i), r});
    return true;
  }

  static std::vector<int64_t> perm_of(const Node& t, size_t rank) {
    std::vector<int64_t> p = t.attr_ints("perm");
    if (p.empty()) for (int64_t d = int64_t(rank) - 1; d >= 0; --d) p.push_back(d);
    for (auto& v : p) v = v < 0 ? v + int64_t(rank) : v;
    return p;
  }

  // Transpose(Transpose(x)) == x -> a same-shape Reshape of x (reshape-chains removes it)
  bool transpose_pair(size_t i) {
    Node& t2 = node(i);
    if (t2.op != OpType::Transpose) return false;
    const int64_t p = prod(t2.inputs[0], OpType::Transpose);
    if (p < 0) return false;
    const Node& t1 = node(size_t(p));
    const size_t rank = shape(t1.inputs[0]).size();
    const auto p1 = perm_of(t1, rank), p2 = perm_of(t2, rank);
    for (size_t k = 0; k < rank; ++k)
      if (p1[size_t(p2[k])] != int64_t(k)) return false;
    t2.op = OpType::Reshape;
    t2.inputs = {t1.inputs[0]};
    t2.attrs = {{"shape", shape(t1.inputs[0])}};
    note("transpose-pair", fmt::format("Transpose '{}' undoes Transpose '{}'", t2.name, t1.name));
    touch({int64_t(i)});
    return true;
  }

  // The MatMul(x, W) of Add(MatMul(x, W), b) with W a 2-D weight [K,N] and b a weight of N values.
  int64_t matmul_plus_bias(const Node& add, std::string* b) const {
    if (add.op != OpType::Add || add.inputs.size() != 2) return -1;
    for (size_t s = 0; s < 2; ++s) {
      const int64_t m = prod(add.inputs[s], OpType::MatMul);
      if (m < 0 || !ix_.single_use(add.inputs[s])) continue;
      const Node& mm = g_.nodes[size_t(m)];
      const std::string& bias = add.inputs[1 - s];
      if (!g_.is_weight(mm.inputs[1]) || g_.is_weight(mm.inputs[0]) || !g_.is_weight(bias)) continue;
      const Shape& ws = shape(mm.inputs[1]);
      if (ws.size() != 2 || numel(shape(bias)) != ws[1] || shape(bias).back() != ws[1]) continue;
      if (shape(add.outputs[0]) != shape(add.inputs[s])) continue;
      *b = bias;
      return m;
    }
    return -1;
  }
  Tensor transposed(const std::string& w, Shape to) const {
    const Tensor& t = g_.weights.at(w);
    const int64_t K = t.shape[0], N = t.shape[1];
    Tensor r(std::move(to));
    for (int64_t k = 0; k < K; ++k)
      for (int64_t j = 0; j < N; ++j) r.data[size_t(j * K + k)] = t.data[size_t(k * N + j)];
    return r;
  }
  Tensor flat(const std::string& b) const { return Tensor(Shape{numel(shape(b))}, g_.weights.at(b).data); }

  // MatMul(x [M,K], W [K,N]) + b -> Gemm(x, W^T, b; transB = 1)
  bool linear_gemm(size_t i) {
    Node& add = node(i);
    std::string b;
    const int64_t m = matmul_plus_bias(add, &b);
    if (m < 0 || shape(node(size_t(m)).inputs[0]).size() != 2) return false;
    const Node& mm = node(size_t(m));
    const Shape& ws = shape(mm.inputs[1]);
    const std::string wt = weight(mm.inputs[1] + ".t", transposed(mm.inputs[1], {ws[1], ws[0]}));
    const std::string bf = weight(b + ".flat", flat(b));
    note("linear-gemm", fmt::format("MatMul '{}' + bias '{}' is a Gemm", mm.name, add.name));
    add.op = OpType::Gemm;
    add.inputs = {mm.inputs[0], wt, bf};
    add.attrs = {{"transB", int64_t(1)}};
    touch({int64_t(i), m});
    return true;
  }

  // Gemm(Flatten(p [B,C,1,1]), W, b) feeding an activation -> Reshape(Conv1x1(p)): a pointwise
  // MLP on a pooled vector (squeeze-excitation written with Linear layers).
  bool pooled_fc_conv(size_t i) {
    Node& gm = node(i);
    if (gm.op != OpType::Gemm || !g_.is_weight(gm.inputs[1]) || (gm.has_input(2) && !g_.is_weight(gm.inputs[2]))) return false;
    if (gm.attr_int("transA", 0) != 0 || gm.attr_float("alpha", 1.f) != 1.f || gm.attr_float("beta", 1.f) != 1.f) return false;
    const auto cs = ix_.consumers.find(gm.outputs[0]);
    if (!ix_.single_use(gm.outputs[0]) || cs == ix_.consumers.end() || !is_activation(node(cs->second[0]).op)) return false;
    const int64_t r = prod_reshape(gm.inputs[0]);
    if (r < 0 || !ix_.single_use(gm.inputs[0])) return false;
    const std::string p = node(size_t(r)).inputs[0];
    const Shape& ps = shape(p);
    if (ps.size() != 4 || ps[2] != 1 || ps[3] != 1) return false;
    const Shape& ws = shape(gm.inputs[1]);
    const bool tb = gm.attr_int("transB", 0) != 0;
    const int64_t C = tb ? ws[1] : ws[0], O = tb ? ws[0] : ws[1];
    if (C != ps[1]) return false;
    Tensor w4(Shape{O, C, 1, 1});
    const Tensor& w = g_.weights.at(gm.inputs[1]);
    for (int64_t o = 0; o < O; ++o)
      for (int64_t c = 0; c < C; ++c) w4.data[size_t(o * C + c)] = tb ? w.data[size_t(o * C + c)] : w.data[size_t(c * O + o)];
    std::vector<std::string> ins{p, weight(gm.inputs[1] + ".conv", std::move(w4))};
    if (gm.has_input(2)) {
      const Tensor& bt = g_.weights.at(gm.inputs[2]);
      if (int64_t(bt.data.size()) != O) return false;
      ins.push_back(weight(gm.inputs[2] + ".conv", Tensor(Shape{O}, bt.data)));
    }
    const std::string out = gm.outputs[0];
    const Shape os = shape(out);
    gm.op = OpType::Conv;
    gm.inputs = std::move(ins);
    gm.attrs = {{"kernel_shape", std::vector<int64_t>{1, 1}}};
    gm.outputs[0] = tensor(out + ".nchw");
    Node rs;
    rs.name = node_name(gm.name + ".flatten");
    rs.op = OpType::Reshape;
    rs.inputs = {gm.outputs[0]};
    rs.attrs = {{"shape", os}};
    rs.outputs = {out};
    added_.push_back(std::move(rs));
    note("pooled-fc-conv", fmt::format("Gemm '{}' on a pooled vector is a 1x1 Conv", gm.name));
    touch({int64_t(i), r});
    return true;
  }

  // MatMul(Transpose(Flatten(x [B,C,H,W]) [B,C,N]) [B,N,C], W [C,O]) + b
  //   -> Transpose(Reshape(Conv1x1(x, W^T, b) [B,O,H,W]) [B,O,N]) [B,N,O]
  bool token_fc_conv(size_t i) {
    Node& add = node(i);
    std::string b;
    const int64_t m = matmul_plus_bias(add, &b);
    if (m < 0) return false;
    const Node& mm = node(size_t(m));
    const int64_t t = prod(mm.inputs[0], OpType::Transpose);
    if (t < 0) return false;
    const Node& tr = node(size_t(t));
    const Shape& fs = shape(tr.inputs[0]);
    if (fs.size() != 3 || perm_of(tr, 3) != std::vector<int64_t>{0, 2, 1}) return false;
    const int64_t f = prod_reshape(tr.inputs[0]);
    if (f < 0) return false;
    const std::string x = node(size_t(f)).inputs[0];
    const Shape& xs = shape(x);
    if (xs.size() != 4 || xs[0] != fs[0] || xs[1] != fs[1] || xs[2] * xs[3] != fs[2]) return false;
    const Shape& ws = shape(mm.inputs[1]);
    const int64_t C = ws[0], O = ws[1];
    const std::string w4 = weight(mm.inputs[1] + ".conv", transposed(mm.inputs[1], {O, C, 1, 1}));
    const std::string bf = weight(b + ".conv", flat(b));
    const std::string conv = emit(OpType::Conv, add.name + ".conv", {x, w4, bf}, {{"kernel_shape", std::vector<int64_t>{1, 1}}});
    const std::string fl = emit(OpType::Reshape, add.name + ".flatten", {conv}, {{"shape", Shape{xs[0], O, fs[2]}}});
    note("token-fc-conv", fmt::format("MatMul '{}' + bias '{}' over the tokens of '{}' is a 1x1 Conv", mm.name, add.name, x));
    add.op = OpType::Transpose;
    add.inputs = {fl};
    add.attrs = {{"perm", std::vector<int64_t>{0, 2, 1}}};
    touch({int64_t(i), m});
    return true;
  }

  // MatMul(a [B,1,N], Transpose(v [B,d,N])) -> Reshape(MatMul(v, Reshape(a) [B,N,1]) [B,d,1]) [B,1,d]
  bool rowvec_matmul(size_t i) {
    Node& mm = node(i);
    if (mm.op != OpType::MatMul) return false;
    const Shape& as = shape(mm.inputs[0]);
    if (as.size() != 3 || as[1] != 1) return false;
    // only attention weights (a softmax row): a query times transposed keys stays as it is
    std::string src = mm.inputs[0];
    for (int64_t r; (r = prod_reshape(src)) >= 0;) src = node(size_t(r)).inputs[0];
    if (ix_.prod(src, OpType::Softmax) == nullptr) return false;
    const int64_t t = prod(mm.inputs[1], OpType::Transpose);
    if (t < 0) return false;
    const Node& tr = node(size_t(t));
    const Shape& vs = shape(tr.inputs[0]);
    if (vs.size() != 3 || perm_of(tr, 3) != std::vector<int64_t>{0, 2, 1} || vs[0] != as[0] || vs[2] != as[2]) return false;
    const std::string at = emit(OpType::Reshape, mm.name + ".column", {mm.inputs[0]}, {{"shape", Shape{as[0], as[2], 1}}});
    const std::string out = mm.outputs[0];
    const Shape os = shape(out);
    mm.inputs = {tr.inputs[0], at};
    mm.outputs[0] = tensor(out + ".column");
    Node rs;
    rs.name = node_name(mm.name + ".row");
    rs.op = OpType::Reshape;
    rs.inputs = {mm.outputs[0]};
    rs.attrs = {{"shape", os}};
    rs.outputs = {out};
    added_.push_back(std::move(rs));
    note("rowvec-matmul", fmt::format("MatMul '{}' of a row vector by a transposed matrix: the matrix times a column", mm.name));
    touch({int64_t(i), t});
    return true;
  }

  // MatMul(Transpose(k (B,d,N)) (B,N,d), q (B,d,1)) -> Reshape(MatMul(Reshape(q) (B,1,d), k) (B,1,N)) (B,N,1)
  bool column_scores(size_t i) {
    Node& mm = node(i);
    if (mm.op != OpType::MatMul || g_.is_weight(mm.inputs[1])) return false;
    const Shape& qs = shape(mm.inputs[1]);
    if (qs.size() != 3 || qs[2] != 1) return false;
    const int64_t t = prod(mm.inputs[0], OpType::Transpose);
    if (t < 0) return false;
    const Node& tr = node(size_t(t));
    const Shape& ks = shape(tr.inputs[0]);
    if (ks.size() != 3 || perm_of(tr, 3) != std::vector<int64_t>{0, 2, 1} || ks[0] != qs[0] || ks[1] != qs[1]) return false;
    const std::string qr = emit(OpType::Reshape, mm.name + ".query_row", {mm.inputs[1]}, {{"shape", Shape{qs[0], 1, qs[1]}}});
    const std::string out = mm.outputs[0];
    const Shape os = shape(out);
    mm.inputs = {qr, tr.inputs[0]};
    mm.outputs[0] = tensor(out + ".row");
    Node rs;
    rs.name = node_name(mm.name + ".column");
    rs.op = OpType::Reshape;
    rs.inputs = {mm.outputs[0]};
    rs.attrs = {{"shape", os}};
    rs.outputs = {out};
    added_.push_back(std::move(rs));
    note("column-scores", fmt::format("MatMul '{}' of transposed keys by a query column: the query row times the keys", mm.name));
    touch({int64_t(i), t});
    return true;
  }

  // Softmax over axis 1 of (B,N,1) -> Reshape(Softmax over the last axis of (B,1,N))
  bool column_softmax(size_t i) {
    Node& sm = node(i);
    if (sm.op != OpType::Softmax) return false;
    const Shape& xs = shape(sm.inputs[0]);
    int64_t axis = sm.attr_int("axis", -1);
    if (axis < 0) axis += int64_t(xs.size());
    if (xs.size() != 3 || xs[2] != 1 || axis != 1 || xs[1] == 1) return false;
    const std::string row = emit(OpType::Reshape, sm.name + ".row", {sm.inputs[0]}, {{"shape", Shape{xs[0], 1, xs[1]}}});
    const std::string out = sm.outputs[0];
    sm.inputs = {row};
    sm.attrs = {{"axis", int64_t(2)}};
    sm.outputs[0] = tensor(out + ".row");
    Node rs;
    rs.name = node_name(sm.name + ".column");
    rs.op = OpType::Reshape;
    rs.inputs = {sm.outputs[0]};
    rs.attrs = {{"shape", xs}};
    rs.outputs = {out};
    added_.push_back(std::move(rs));
    note("column-scores", fmt::format("Softmax '{}' over a column is a Softmax over a row", sm.name));
    touch({int64_t(i)});
    return true;
  }

  // The scalar Mul producing t, seen through single-use reshapes (its index), else -1.
  int64_t scalar_mul_behind(const std::string& t, float* c) const {
    std::string u = t;
    for (int hops = 0; hops < 8; ++hops) {
      if (!ix_.single_use(u)) return -1;
      if (const int64_t m = prod(u, OpType::Mul); m >= 0) {
        const Node& mul = g_.nodes[size_t(m)];
        if (scalar(mul.inputs[1], c) && !g_.is_weight(mul.inputs[0])) return m;
        return -1;
      }
      const int64_t r = prod_reshape(u);
      if (r < 0) return -1;
      u = g_.nodes[size_t(r)].inputs[0];
    }
    return -1;
  }

  // MatMul(a, b) * c -> MatMul(a * c, b); MatMul(a, Mul(b, c)) -> MatMul(a * c, b)
  bool scale_to_query(size_t i) {
    Node& n = node(i);
    float c;
    if (n.op == OpType::Mul && scalar(n.inputs[1], &c)) {
      const int64_t m = prod(n.inputs[0], OpType::MatMul);
      if (m < 0 || !ix_.single_use(n.inputs[0]) || g_.is_weight(node(size_t(m)).inputs[0])) return false;
      Node& mm = node(size_t(m));
      if (shape(n.outputs[0]) != shape(mm.outputs[0])) return false;
      const std::string a = mm.inputs[0];
      mm.inputs[0] = emit(OpType::Mul, n.name + ".query", {a, n.inputs[1]}, {});
      // the Mul becomes a same-shape Reshape of the MatMul (reshape-chains removes it)
      n.op = OpType::Reshape;
      n.inputs = {mm.outputs[0]};
      n.attrs = {{"shape", shape(mm.outputs[0])}};
      note("scale-to-query", fmt::format("scale {:g} of the scores '{}' moved onto the MatMul's first operand", c, n.name));
      touch({int64_t(i), m});
      return true;
    }
    if (n.op != OpType::MatMul || g_.is_weight(n.inputs[0])) return false;
    const int64_t s = scalar_mul_behind(n.inputs[1], &c);
    if (s < 0) return false;
    Node& mul = node(size_t(s));
    const std::string scale = mul.inputs[1];
    mul.op = OpType::Reshape;
    mul.inputs = {mul.inputs[0]};
    mul.attrs = {{"shape", shape(mul.outputs[0])}};
    n.inputs[0] = emit(OpType::Mul, n.name + ".query", {n.inputs[0], scale}, {});
    note("scale-to-query", fmt::format("scale {:g} of MatMul '{}''s second operand moved onto its first", c, n.name));
    touch({int64_t(i), s});
    return true;
  }

  // Conv2d with a (k,1) / (1,k) kernel, one channel in and out, no bias, on (B,1,L,1) / (B,1,1,L)
  //   -> Reshape(Conv1d(Reshape(x) (B,1,L)) (B,1,L)) (ECA written with Conv2d)
  bool conv_kx1_1d(size_t i) {
    Node& cv = node(i);
    if (cv.op != OpType::Conv || !g_.is_weight(cv.inputs[1]) || cv.has_input(2) || cv.attr_int("group", 1) != 1) return false;
    const Shape& ws = shape(cv.inputs[1]);
    const Shape& xs = shape(cv.inputs[0]);
    if (ws.size() != 4 || ws[0] != 1 || ws[1] != 1 || xs.size() != 4 || xs[1] != 1) return false;
    const int along = (ws[3] == 1 && xs[3] == 1) ? 2 : (ws[2] == 1 && xs[2] == 1) ? 3 : -1;
    if (along < 0 || ws[size_t(along)] == 1) return false;
    const auto strides = cv.attr_ints("strides", {1, 1}), dil = cv.attr_ints("dilations", {1, 1});
    const auto pads = cv.attr_ints("pads", {0, 0, 0, 0});
    if (pads.size() != 4 || strides != std::vector<int64_t>{1, 1} || dil != std::vector<int64_t>{1, 1}) return false;
    const size_t a = size_t(along - 2), o = 1 - a;
    if (pads[o] != 0 || pads[o + 2] != 0) return false;
    const int64_t k = ws[size_t(along)], L = xs[size_t(along)];
    const std::string x3 = emit(OpType::Reshape, cv.name + ".line", {cv.inputs[0]}, {{"shape", Shape{xs[0], 1, L}}});
    const std::string w3 = weight(cv.inputs[1] + ".1d", Tensor(Shape{1, 1, k}, g_.weights.at(cv.inputs[1]).data));
    const std::string out = cv.outputs[0];
    const Shape os = shape(out);
    cv.inputs = {x3, w3};
    cv.attrs = {{"kernel_shape", std::vector<int64_t>{k}}, {"pads", std::vector<int64_t>{pads[a], pads[a + 2]}},
                {"strides", std::vector<int64_t>{1}}, {"dilations", std::vector<int64_t>{1}}};
    cv.outputs[0] = tensor(out + ".line");
    Node rs;
    rs.name = node_name(cv.name + ".back");
    rs.op = OpType::Reshape;
    rs.inputs = {cv.outputs[0]};
    rs.attrs = {{"shape", os}};
    rs.outputs = {out};
    added_.push_back(std::move(rs));
    note("conv-kx1-1d", fmt::format("Conv '{}' ({}-tap kernel along one axis, one channel) is a Conv1d", cv.name, k));
    touch({int64_t(i)});
    return true;
  }

  // b + s*(a - b) (any operand order) -> s*a + (1 - s)*b
  bool gate_lerp(size_t i) {
    Node& add = node(i);
    if (add.op != OpType::Add || add.inputs.size() != 2) return false;
    for (size_t u = 0; u < 2; ++u) {
      const std::string& b = add.inputs[1 - u];
      const int64_t m = prod(add.inputs[u], OpType::Mul);
      if (m < 0 || !ix_.single_use(add.inputs[u])) continue;
      const Node& mul = node(size_t(m));
      for (size_t v = 0; v < 2; ++v) {
        const int64_t d = prod(mul.inputs[v], OpType::Sub);
        if (d < 0 || !ix_.single_use(mul.inputs[v])) continue;
        const Node& sub = node(size_t(d));
        if (sub.inputs[1] != b || g_.is_weight(sub.inputs[0])) continue;
        const std::string s = mul.inputs[1 - v], a = sub.inputs[0];
        const Shape& os = shape(add.outputs[0]);
        if (shape(s) != os || shape(a) != os || shape(b) != os) continue;
        const std::string one = weight(add.name + ".one", Tensor(Shape{1}, 1.f));
        const std::string sa = emit(OpType::Mul, add.name + ".gate_a", {s, a}, {});
        const std::string inv = emit(OpType::Sub, add.name + ".gate_inv", {one, s}, {});
        const std::string ib = emit(OpType::Mul, add.name + ".gate_b", {inv, b}, {});
        note("gate-lerp", fmt::format("b + s*(a - b) at '{}' written s*a + (1 - s)*b", add.name));
        add.inputs = {sa, ib};
        touch({int64_t(i), m, d});
        return true;
      }
    }
    return false;
  }

  // Add(y, zeros W) whose readers are all binary element-wise ops with the other operand shaped like
  // the Add: they broadcast y themselves, so they read y
  bool broadcast_noop(size_t i) {
    Node& add = node(i);
    if (add.op != OpType::Add || add.inputs.size() != 2 || !g_.is_weight(add.inputs[1]) || ix_.outputs.count(add.outputs[0]))
      return false;
    const Tensor& z = g_.weights.at(add.inputs[1]);
    const Shape& os = shape(add.outputs[0]);
    if (z.shape != os || std::any_of(z.data.begin(), z.data.end(), [](float v) { return v != 0.f; })) return false;
    const auto it = ix_.consumers.find(add.outputs[0]);
    if (it == ix_.consumers.end()) return false;
    for (size_t c : it->second) {
      const Node& r = node(c);
      const bool ew = r.op == OpType::Add || r.op == OpType::Sub || r.op == OpType::Mul || r.op == OpType::Div;
      if (touched_[c] || !ew || r.inputs.size() != 2 || r.inputs[0] == r.inputs[1]) return false;
      const std::string& other = r.inputs[0] == add.outputs[0] ? r.inputs[1] : r.inputs[0];
      if (shape(other) != os) return false;
    }
    for (size_t c : it->second) {
      for (auto& in : node(c).inputs)
        if (in == add.outputs[0]) in = add.inputs[0];
      touched_[c] = true;
    }
    note("broadcast-noop", fmt::format("Add '{}' of zeros only broadcasts: its readers read '{}'", add.name, add.inputs[0]));
    touch({int64_t(i)});
    return true;
  }

  std::set<std::string> fresh_names_, fresh_nodes_;
};

}  // namespace

int normalize_equivalent_forms(ir::Graph& g, PassContext& ctx) {
  int n = fixpoint(g, [&](ir::Graph& gr) { return Round(gr, ctx).run(); });
  if (n > 0) n += collapse_reshapes(g, ctx);
  return n;
}

}  // namespace vilrt::compiler
