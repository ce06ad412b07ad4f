// Decomposed ops -> their IR op, through one pattern table (kPatterns below): HardSwish, GELU (erf
// form), LayerNorm, and a gamma / beta after a LayerNorm. The same table serves the compile
// pipeline (`canonicalize`) and the ONNX importer (which names the fused nodes after their scope).
//
// A pattern is a function that, given an anchor node of its op, checks the subgraph around it
// through the Matcher and, on a match, calls Matcher::fuse: the last node of the pattern becomes the
// fused op in place (keeping its output name) and the others are marked dead. Every constant is
// compared with kPatternTolerance (passes.h). Adding a pattern: one function + one table line.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

// Producer / consumer index over one round; nodes rewritten this round are marked dead, so later
// matches in the round never reuse them. Use counts may include dead readers: conservative.
class Matcher {
 public:
  Matcher(ir::Graph& graph, PassContext& ctx, const CanonicalizeOptions& opts)
      : g(graph), dead(graph.nodes.size(), false), ctx_(ctx), opts_(opts) {
    for (size_t i = 0; i < g.nodes.size(); ++i) {
      for (const auto& o : g.nodes[i].outputs) prod_[o] = i;
      for (const auto& in : g.nodes[i].inputs)
        if (!in.empty()) cons_[in].push_back(i);
    }
    for (const auto& o : g.outputs) ++extra_uses_[o];
    for (const auto& o : g.training_outputs) ++extra_uses_[o];
  }

  ir::Graph& g;
  std::vector<bool> dead;

  // Readers of t (input slots) plus graph / training outputs naming it.
  size_t uses(const std::string& t) const {
    size_t n = 0;
    if (auto it = cons_.find(t); it != cons_.end()) n += it->second.size();
    if (auto it = extra_uses_.find(t); it != extra_uses_.end()) n += size_t(it->second);
    return n;
  }
  // The live, inference-only node producing t, if its op is `op`.
  Node* producer(const std::string& t, OpType op) {
    auto it = prod_.find(t);
    if (it == prod_.end() || dead[it->second]) return nullptr;
    Node& n = g.nodes[it->second];
    return n.op == op && !n.training_only ? &n : nullptr;
  }
  // The only reader of t (t has no other use), if its op is `op`.
  Node* sole_consumer(const std::string& t, OpType op) {
    if (uses(t) != 1) return nullptr;
    auto it = cons_.find(t);
    if (it == cons_.end()) return nullptr;
    Node& n = g.nodes[it->second[0]];
    return !dead[it->second[0]] && n.op == op && !n.training_only ? &n : nullptr;
  }
  std::vector<Node*> consumers(const std::string& t) {
    std::vector<Node*> r;
    if (auto it = cons_.find(t); it != cons_.end())
      for (size_t i : it->second) r.push_back(&g.nodes[i]);
    return r;
  }
  // For a 2-input node, the input that is not t ("" if t is not an input).
  static std::string other(const Node& n, const std::string& t) {
    if (n.inputs.size() != 2) return {};
    if (n.inputs[0] == t) return n.inputs[1];
    if (n.inputs[1] == t) return n.inputs[0];
    return {};
  }
  static bool close(double v, double want) { return std::fabs(v - want) <= kPatternTolerance * std::max(1.0, std::fabs(want)); }
  // t is a single-element weight equal to `want` within kPatternTolerance.
  bool scalar(const std::string& t, double want) const {
    double v;
    return scalar_value(t, v) && close(v, want);
  }
  bool scalar_value(const std::string& t, double& v) const {
    auto it = g.weights.find(t);
    if (it == g.weights.end() || it->second.data.size() != 1) return false;
    v = it->second.data[0];
    return true;
  }
  const Shape& shape(const std::string& t) const { return g.shape_of(t); }

  // `last` becomes `op(inputs; attrs)`, keeping its output; `absorbed` are marked dead. The fused
  // node is named by CanonicalizeOptions::name_fused from `scope` (else keeps its name).
  void fuse(const char* pattern, Node& last, OpType op, std::vector<std::string> inputs, ir::Attrs attrs,
            const std::vector<const Node*>& absorbed, const std::string& scope) {
    const std::string old = last.name;
    if (opts_.name_fused) last.name = opts_.name_fused(scope, op);
    last.op = op;
    last.inputs = std::move(inputs);
    last.attrs = std::move(attrs);
    if (last.name != old) ctx_.absorb(last.name, old);
    size_t count = 1;
    for (const Node* n : absorbed) {
      if (!n || n == &last) continue;
      dead[size_t(n - g.nodes.data())] = true;
      ctx_.absorb(last.name, n->name);
      ++count;
    }
    ctx_.note(fmt::format("{}: {} nodes ending at '{}' are {}", pattern, count, old, ir::op_name(op)));
  }

  // Drops the dead nodes (order kept: the fused node sits where the pattern's last node was).
  void erase_dead() {
    std::vector<Node> nodes;
    for (size_t i = 0; i < g.nodes.size(); ++i)
      if (!dead[i]) nodes.push_back(std::move(g.nodes[i]));
    g.nodes = std::move(nodes);
  }

 private:
  PassContext& ctx_;
  const CanonicalizeOptions& opts_;
  std::unordered_map<std::string, size_t> prod_;
  std::unordered_map<std::string, std::vector<size_t>> cons_;
  std::unordered_map<std::string, int> extra_uses_;
};

// x * HardSigmoid(x; alpha = 1/6, beta = 1/2) -> HardSwish(x)
bool match_hardswish(Matcher& m, Node& mul) {
  if (mul.inputs.size() != 2) return false;
  for (size_t k = 0; k < 2; ++k) {
    Node* h = m.producer(mul.inputs[k], OpType::HardSigmoid);
    if (!h || h->inputs[0] != mul.inputs[1 - k] || m.uses(h->outputs[0]) != 1) continue;
    if (!Matcher::close(ir::attr_float(*h, "alpha"), 1.0 / 6.0) || !Matcher::close(ir::attr_float(*h, "beta"), 0.5)) continue;
    m.fuse("hardswish", mul, OpType::HardSwish, {h->inputs[0]}, {}, {h}, mul.name);
    return true;
  }
  return false;
}

// x * 0.5 * (1 + erf(x / sqrt 2)) in any association and operand order -> Gelu(x); anchor: the Erf.
bool match_gelu(Matcher& m, Node& erf) {
  const std::string& t = erf.inputs[0];
  Node* d = m.producer(t, OpType::Div);
  if (d && !m.scalar(d->inputs[1], std::sqrt(2.0))) d = nullptr;
  std::string x = d ? d->inputs[0] : std::string();
  if (!d) {
    d = m.producer(t, OpType::Mul);
    if (d && m.scalar(d->inputs[1], 1.0 / std::sqrt(2.0))) x = d->inputs[0];
    else if (d && m.scalar(d->inputs[0], 1.0 / std::sqrt(2.0))) x = d->inputs[1];
    else d = nullptr;
  }
  if (!d || m.uses(t) != 1) return false;
  Node* add = m.sole_consumer(erf.outputs[0], OpType::Add);
  if (!add || !m.scalar(Matcher::other(*add, erf.outputs[0]), 1.0)) return false;
  Node* m1 = m.sole_consumer(add->outputs[0], OpType::Mul);
  if (!m1) return false;
  const std::string o1 = Matcher::other(*m1, add->outputs[0]);
  Node* fin = nullptr;
  Node* half = nullptr;
  if (o1 == x) {  // ((1 + erf) * x) * 0.5
    Node* m2 = m.sole_consumer(m1->outputs[0], OpType::Mul);
    if (m2 && m.scalar(Matcher::other(*m2, m1->outputs[0]), 0.5)) fin = m2;
  } else if (m.scalar(o1, 0.5)) {  // ((1 + erf) * 0.5) * x
    Node* m2 = m.sole_consumer(m1->outputs[0], OpType::Mul);
    if (m2 && Matcher::other(*m2, m1->outputs[0]) == x) fin = m2;
  } else if (Node* h = m.producer(o1, OpType::Mul); h && m.uses(o1) == 1 && m.scalar(Matcher::other(*h, x), 0.5)) {
    fin = m1;  // (x * 0.5) * (1 + erf)
    half = h;
  }
  if (!fin) return false;
  m.fuse("gelu", *fin, OpType::Gelu, {x}, {}, {d, &erf, add, m1, half}, fin->name);
  return true;
}

// Sorted, non-negative reduction axes of a keepdims ReduceMean (all axes when none are given).
std::vector<int64_t> mean_axes(const Node& r, int64_t rank) {
  std::vector<int64_t> axes = r.attr_ints("axes");
  if (axes.empty()) {
    axes.resize(size_t(rank));
    std::iota(axes.begin(), axes.end(), 0);
  }
  for (auto& a : axes) a = a < 0 ? a + rank : a;
  std::sort(axes.begin(), axes.end());
  return axes;
}

// ReduceMean / Sub / Pow(2) (or d*d) / ReduceMean / Add(eps) / Sqrt / Div [/ Mul gamma [/ Add beta]]
// over trailing axes -> LayerNorm(x[, gamma[, beta]]; axis = first normalised axis, epsilon).
// Anchor: the first ReduceMean.
bool match_layernorm(Matcher& m, Node& r1) {
  if (r1.attr_int("keepdims", 1) != 1) return false;
  const std::string x = r1.inputs[0];
  const int64_t rank = int64_t(m.shape(x).size());
  const std::vector<int64_t> axes = mean_axes(r1, rank);
  for (size_t k = 0; k < axes.size(); ++k)
    if (axes[k] != rank - int64_t(axes.size()) + int64_t(k)) return false;
  const int64_t axis0 = axes.front();
  Node* sub = m.sole_consumer(r1.outputs[0], OpType::Sub);
  if (!sub || sub->inputs[0] != x || sub->inputs[1] != r1.outputs[0]) return false;
  const std::string d = sub->outputs[0];
  // d has two reading nodes and no other use: the square (Pow(d, 2), or d * d reading it twice) and the Div.
  auto cs = m.consumers(d);
  const size_t slots = cs.size();
  cs.erase(std::unique(cs.begin(), cs.end()), cs.end());
  if (cs.size() != 2 || m.uses(d) != slots) return false;
  Node* sq = nullptr;
  Node* div = nullptr;
  for (Node* c : cs) {
    if (c->op == OpType::Pow && c->inputs[0] == d && m.scalar(c->inputs[1], 2.0)) sq = c;
    else if (c->op == OpType::Mul && c->inputs[0] == d && c->inputs[1] == d) sq = c;
    else if (c->op == OpType::Div && c->inputs[0] == d) div = c;
  }
  if (!sq || !div) return false;
  Node* r2 = m.sole_consumer(sq->outputs[0], OpType::ReduceMean);
  if (!r2 || r2->attr_int("keepdims", 1) != 1 || mean_axes(*r2, rank) != axes) return false;
  Node* add = m.sole_consumer(r2->outputs[0], OpType::Add);
  double eps = 0;
  if (!add || !m.scalar_value(Matcher::other(*add, r2->outputs[0]), eps) || !(eps >= 0 && eps < 1)) return false;
  Node* sqrt = m.sole_consumer(add->outputs[0], OpType::Sqrt);
  if (!sqrt || m.uses(sqrt->outputs[0]) != 1 || div->inputs[1] != sqrt->outputs[0]) return false;
  const Shape& xs = m.shape(x);
  const Shape norm(xs.begin() + axis0, xs.end());
  auto is_param = [&](const std::string& w) { return m.g.is_weight(w) && m.g.weights.at(w).shape == norm; };
  Node* fin = div;
  std::vector<std::string> ins{x};
  Node* mul = m.sole_consumer(div->outputs[0], OpType::Mul);
  Node* badd = nullptr;
  if (mul && is_param(Matcher::other(*mul, div->outputs[0]))) {
    ins.push_back(Matcher::other(*mul, div->outputs[0]));
    fin = mul;
    badd = m.sole_consumer(mul->outputs[0], OpType::Add);
    if (badd && is_param(Matcher::other(*badd, mul->outputs[0]))) {
      ins.push_back(Matcher::other(*badd, mul->outputs[0]));
      fin = badd;
    } else {
      badd = nullptr;
    }
  } else {
    mul = nullptr;
  }
  m.fuse("layernorm", *fin, OpType::LayerNorm, std::move(ins), {{"axis", axis0}, {"epsilon", float(eps)}},
         {&r1, sub, sq, r2, add, sqrt, div, mul, badd}, r1.name);
  return true;
}

// The LayerNorm producing one operand of a binary `n` (single use, at most `max_inputs` inputs)
// when the other operand is a weight shaped like the normalised dims; returns it and that weight.
Node* affine_of_layernorm(Matcher& m, Node& n, size_t max_inputs, std::string* w) {
  if (n.inputs.size() != 2) return nullptr;
  for (size_t s = 0; s < 2; ++s) {
    Node* ln = m.producer(n.inputs[s], OpType::LayerNorm);
    if (!ln || m.uses(n.inputs[s]) != 1 || ln->inputs.size() > max_inputs || !m.g.is_weight(n.inputs[1 - s])) continue;
    const Shape& xs = m.shape(ln->inputs[0]);
    int64_t axis = ln->attr_int("axis", -1);
    if (axis < 0) axis += int64_t(xs.size());
    if (axis < 0 || axis >= int64_t(xs.size()) || m.shape(n.inputs[1 - s]) != Shape(xs.begin() + axis, xs.end())) continue;
    *w = n.inputs[1 - s];
    return ln;
  }
  return nullptr;
}

// LayerNorm(x) * gamma -> LayerNorm(x, gamma)
bool match_layernorm_scale(Matcher& m, Node& mul) {
  std::string gamma;
  Node* ln = affine_of_layernorm(m, mul, 1, &gamma);
  if (!ln) return false;
  m.fuse("layernorm-scale", mul, OpType::LayerNorm, {ln->inputs[0], gamma}, ln->attrs, {ln}, ln->name);
  return true;
}

// LayerNorm(x[, gamma]) + beta -> LayerNorm(x, gamma or ones, beta)
bool match_layernorm_shift(Matcher& m, Node& add) {
  std::string beta;
  Node* ln = affine_of_layernorm(m, add, 2, &beta);
  if (!ln) return false;
  std::vector<std::string> ins = ln->inputs;
  if (ins.size() == 1) ins.push_back(m.g.add_weight(fresh_weight(m.g, add.name + ".ones"), Tensor(m.shape(beta), 1.f)));
  ins.push_back(beta);
  m.fuse("layernorm-shift", add, OpType::LayerNorm, std::move(ins), ln->attrs, {ln}, ln->name);
  return true;
}

struct Pattern {
  const char* name;  // PassContext log, per-pattern counts, the ONNX importer's metadata
  OpType anchor;     // the op of the node the matcher starts from
  bool (*match)(Matcher&, Node& anchor);
};

// Tried in this order, each over the whole graph, every round.
constexpr Pattern kPatterns[] = {
    {"layernorm", OpType::ReduceMean, match_layernorm},
    {"gelu", OpType::Erf, match_gelu},
    {"hardswish", OpType::Mul, match_hardswish},
    {"layernorm-scale", OpType::Mul, match_layernorm_scale},
    {"layernorm-shift", OpType::Add, match_layernorm_shift},
};

}  // namespace

int canonicalize_ops(ir::Graph& g, PassContext& ctx, const CanonicalizeOptions& opts, std::map<std::string, int>* per_pattern) {
  int total = 0;
  for (int round = 0; round < 16; ++round) {  // a fused node can complete another pattern
    Matcher m(g, ctx, opts);
    int n = 0;
    for (const Pattern& p : kPatterns) {
      for (size_t i = 0; i < g.nodes.size(); ++i) {
        Node& nd = g.nodes[i];
        if (m.dead[i] || nd.training_only || nd.op != p.anchor) continue;
        if (!p.match(m, nd)) continue;
        ++n;
        if (per_pattern) ++(*per_pattern)[p.name];
      }
    }
    m.erase_dead();
    total += n;
    if (n == 0) break;
  }
  ir::infer_shapes(g);
  return total;
}

int canonicalize_ops(ir::Graph& g, PassContext& ctx) { return canonicalize_ops(g, ctx, CanonicalizeOptions{}); }

}  // namespace vilrt::compiler
