#include "passes.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <unordered_map>

#include "const.h"
#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::onnx::detail {

using ir::Node;
using ir::OpType;

void fold_weight_nodes(ir::Graph& g) {
  std::vector<Node> kept;
  for (auto& n : g.nodes) {
    bool all_w = !n.training_only && !n.inputs.empty();
    for (const auto& in : n.inputs)
      if (!in.empty() && !g.is_weight(in)) all_w = false;
    if (!all_w || n.outputs.size() != 1) { kept.push_back(std::move(n)); continue; }
    std::vector<const Tensor*> ins;
    for (const auto& in : n.inputs) ins.push_back(in.empty() ? nullptr : &g.weights.at(in));
    std::vector<Tensor> out;
    try {
      std::vector<std::optional<Shape>> shapes;
      for (const Tensor* t : ins) shapes.emplace_back(t ? std::optional<Shape>(t->shape) : std::nullopt);
      const auto os = ir::op_schema(n.op).infer(n, shapes);
      checked_numel(os.at(0));
      // Bound the work too (the reference kernels are naive loops).
      const auto& macs = ir::op_schema(n.op).macs;
      if (macs && macs(n, shapes, os) > 1e9) throw ConstError{"too much work to fold"};
      out = ref::run_node(n, ins);
    } catch (const ConstError&) {
      kept.push_back(std::move(n));
      continue;
    }
    g.add_weight(n.outputs[0], std::move(out.at(0)));
  }
  g.nodes = std::move(kept);
}

void remove_dead(ir::Graph& g) {
  std::set<std::string> live(g.outputs.begin(), g.outputs.end());
  live.insert(g.training_outputs.begin(), g.training_outputs.end());
  std::vector<bool> keep(g.nodes.size(), false);
  for (size_t i = g.nodes.size(); i-- > 0;) {
    const Node& n = g.nodes[i];
    keep[i] = std::any_of(n.outputs.begin(), n.outputs.end(), [&](const std::string& o) { return live.count(o) != 0; });
    if (keep[i]) live.insert(n.inputs.begin(), n.inputs.end());
  }
  std::vector<Node> nodes;
  for (size_t i = 0; i < g.nodes.size(); ++i)
    if (keep[i]) nodes.push_back(std::move(g.nodes[i]));
  g.nodes = std::move(nodes);
  for (auto it = g.weights.begin(); it != g.weights.end();) {
    if (live.count(it->first)) ++it;
    else it = g.weights.erase(it);
  }
}

namespace {
// "/rgb/stage2/stage2.4/block/block.0/block.0.0/Conv" -> "rgb.stage2.4.block.0.0": PyTorch scopes
// repeat the parent's name as a prefix ("stage2" then "stage2.4").
std::string module_path(const std::string& node_name) {
  std::vector<std::string> parts;
  size_t p = 0;
  std::vector<std::string> comps;
  while (p < node_name.size()) {
    const size_t q = std::min(node_name.find('/', p), node_name.size());
    if (q > p) comps.push_back(node_name.substr(p, q - p));
    p = q + 1;
  }
  if (comps.size() < 2) return {};
  comps.pop_back();  // the op ("Conv")
  for (const auto& c : comps) {
    if (!parts.empty() && c.size() > parts.back().size() && c.compare(0, parts.back().size() + 1, parts.back() + ".") == 0)
      parts.back() = c;
    else
      parts.push_back(c);
  }
  std::string r;
  for (const auto& s : parts) r += (r.empty() ? "" : ".") + s;
  return r;
}
}  // namespace

void name_anonymous_weights(ir::Graph& g) {
  std::unordered_map<std::string, std::vector<std::pair<size_t, size_t>>> uses;
  for (size_t i = 0; i < g.nodes.size(); ++i)
    for (size_t k = 0; k < g.nodes[i].inputs.size(); ++k) uses[g.nodes[i].inputs[k]].push_back({i, k});
  std::vector<std::string> anon;
  for (const auto& kv : g.weights)
    if (kv.first.rfind("onnx::", 0) == 0) anon.push_back(kv.first);
  std::set<std::string> taken;
  for (const auto& kv : g.weights) taken.insert(kv.first);
  for (const auto& n : g.nodes) taken.insert(n.outputs.begin(), n.outputs.end());
  for (const auto& in : g.inputs) taken.insert(in.name);
  for (const auto& w : anon) {
    const auto& u = uses[w];
    if (u.size() != 1) continue;
    ir::Node& n = g.nodes[u[0].first];
    const std::string path = module_path(n.name);
    if (path.empty() || (n.op != OpType::Conv && n.op != OpType::Gemm && n.op != OpType::MatMul)) continue;
    const size_t k = u[0].second;
    std::string nm = path + (k == 2 ? ".bias" : ".weight");
    if (taken.count(nm)) continue;
    taken.insert(nm);
    auto node = g.weights.extract(w);
    node.key() = nm;
    g.weights.insert(std::move(node));
    n.inputs[k] = nm;
  }
}

namespace {

std::string scope_of(const std::string& name) {
  const size_t p = name.rfind('/');
  return p == std::string::npos || p == 0 ? name : name.substr(0, p);
}

class Matcher {
 public:
  explicit Matcher(ir::Graph& g) : g_(g), dead_(g.nodes.size(), false) {
    for (size_t i = 0; i < g.nodes.size(); ++i) {
      for (const auto& o : g.nodes[i].outputs) prod_[o] = i;
      for (const auto& in : g.nodes[i].inputs)
        if (!in.empty()) cons_[in].push_back(i);
    }
    for (const auto& o : g.outputs) ++extra_uses_[o];
    for (const auto& o : g.training_outputs) ++extra_uses_[o];
  }

  ir::Graph& g_;
  std::vector<bool> dead_;

  size_t uses(const std::string& t) const {
    size_t n = 0;
    if (auto it = cons_.find(t); it != cons_.end()) n += it->second.size();
    if (auto it = extra_uses_.find(t); it != extra_uses_.end()) n += size_t(it->second);
    return n;
  }
  // The node producing t if it has op `op`, is alive and inference-only.
  Node* producer(const std::string& t, OpType op) {
    auto it = prod_.find(t);
    if (it == prod_.end() || dead_[it->second]) return nullptr;
    Node& n = g_.nodes[it->second];
    return n.op == op && !n.training_only ? &n : nullptr;
  }
  // The only consumer of t, if it has op `op` (and t has no other use).
  Node* sole_consumer(const std::string& t, OpType op) {
    if (uses(t) != 1) return nullptr;
    auto it = cons_.find(t);
    if (it == cons_.end()) return nullptr;
    Node& n = g_.nodes[it->second[0]];
    return !dead_[it->second[0]] && n.op == op && !n.training_only ? &n : nullptr;
  }
  std::vector<Node*> consumers(const std::string& t) {
    std::vector<Node*> r;
    if (auto it = cons_.find(t); it != cons_.end())
      for (size_t i : it->second) r.push_back(&g_.nodes[i]);
    return r;
  }
  // For a 2-input node, the input that is not t ("" if t is not an input).
  static std::string other(const Node& n, const std::string& t) {
    if (n.inputs.size() != 2) return {};
    if (n.inputs[0] == t) return n.inputs[1];
    if (n.inputs[1] == t) return n.inputs[0];
    return {};
  }
  bool scalar(const std::string& t, double want, double tol = 1e-6) const {
    double v;
    return scalar_value(t, v) && std::fabs(v - want) <= tol * std::max(1.0, std::fabs(want));
  }
  bool scalar_value(const std::string& t, double& v) const {
    auto it = g_.weights.find(t);
    if (it == g_.weights.end() || it->second.data.size() != 1) return false;
    v = it->second.data[0];
    return true;
  }
  void kill(const Node* n) { dead_[size_t(n - g_.nodes.data())] = true; }
  const Shape& shape(const std::string& t) const { return g_.value(t).shape; }

  void erase_dead() {
    std::vector<Node> nodes;
    for (size_t i = 0; i < g_.nodes.size(); ++i)
      if (!dead_[i]) nodes.push_back(std::move(g_.nodes[i]));
    g_.nodes = std::move(nodes);
  }

 private:
  std::unordered_map<std::string, size_t> prod_;
  std::unordered_map<std::string, std::vector<size_t>> cons_;
  std::unordered_map<std::string, int> extra_uses_;
};

// x * HardSigmoid(x; alpha=1/6, beta=0.5) -> HardSwish(x)
bool match_hardswish(Matcher& m, Node& mul) {
  if (mul.op != OpType::Mul || mul.inputs.size() != 2) return false;
  for (size_t k = 0; k < 2; ++k) {
    Node* h = m.producer(mul.inputs[k], OpType::HardSigmoid);
    if (!h || h->inputs[0] != mul.inputs[1 - k] || m.uses(h->outputs[0]) != 1) continue;
    if (std::fabs(h->attr_float("alpha", 0.2f) - 1.0 / 6.0) > 1e-6 || std::fabs(h->attr_float("beta", 0.5f) - 0.5) > 1e-6) continue;
    const std::string x = h->inputs[0];
    m.kill(h);
    mul.name = scope_of(mul.name) + "/HardSwish";
    mul.op = OpType::HardSwish;
    mul.inputs = {x};
    mul.attrs.clear();
    return true;
  }
  return false;
}

// x * 0.5 * (1 + erf(x / sqrt 2)) in the orders exporters emit -> Gelu(x)
bool match_gelu(Matcher& m, Node& erf) {
  if (erf.op != OpType::Erf) return false;
  const std::string& t = erf.inputs[0];
  Node* d = m.producer(t, OpType::Div);
  if (d && !m.scalar(d->inputs[1], std::sqrt(2.0), 1e-5)) d = nullptr;
  if (!d) {
    d = m.producer(t, OpType::Mul);
    if (d && !m.scalar(d->inputs[1], 1.0 / std::sqrt(2.0), 1e-5)) d = nullptr;
  }
  if (!d || m.uses(t) != 1) return false;
  const std::string x = d->inputs[0];
  Node* add = m.sole_consumer(erf.outputs[0], OpType::Add);
  if (!add || !m.scalar(Matcher::other(*add, erf.outputs[0]), 1.0)) return false;
  Node* m1 = m.sole_consumer(add->outputs[0], OpType::Mul);
  if (!m1) return false;
  const std::string o1 = Matcher::other(*m1, add->outputs[0]);
  Node* fin = nullptr;
  Node* half = nullptr;
  if (o1 == x) {
    Node* m2 = m.sole_consumer(m1->outputs[0], OpType::Mul);
    if (m2 && m.scalar(Matcher::other(*m2, m1->outputs[0]), 0.5)) fin = m2;
  } else if (m.scalar(o1, 0.5)) {
    Node* m2 = m.sole_consumer(m1->outputs[0], OpType::Mul);
    if (m2 && Matcher::other(*m2, m1->outputs[0]) == x) fin = m2;
  } else if (Node* h = m.producer(o1, OpType::Mul); h && m.uses(o1) == 1 && m.scalar(Matcher::other(*h, x), 0.5)) {
    fin = m1;
    half = h;
  }
  if (!fin) return false;
  m.kill(d);
  m.kill(&erf);
  m.kill(add);
  if (fin != m1) m.kill(m1);
  if (half) m.kill(half);
  fin->name = scope_of(fin->name) + "/Gelu";
  fin->op = OpType::Gelu;
  fin->inputs = {x};
  fin->attrs.clear();
  return true;
}

// ReduceMean/Sub/Pow/ReduceMean/Add/Sqrt/Div[/Mul gamma[/Add beta]] over trailing axes -> LayerNorm
bool match_layernorm(Matcher& m, Node& r1) {
  if (r1.op != OpType::ReduceMean || r1.attr_int("keepdims", 1) != 1) return false;
  const std::string x = r1.inputs[0];
  const int64_t rank = int64_t(m.shape(x).size());
  std::vector<int64_t> axes = r1.attr_ints("axes");
  if (axes.empty()) { axes.resize(size_t(rank)); std::iota(axes.begin(), axes.end(), 0); }
  for (auto& a : axes) a = a < 0 ? a + rank : a;
  std::sort(axes.begin(), axes.end());
  for (size_t k = 0; k < axes.size(); ++k)
    if (axes[k] != rank - int64_t(axes.size()) + int64_t(k)) return false;
  const int64_t axis0 = axes.front();
  Node* sub = m.sole_consumer(r1.outputs[0], OpType::Sub);
  if (!sub || sub->inputs[0] != x || sub->inputs[1] != r1.outputs[0]) return false;
  const std::string d = sub->outputs[0];
  auto cs = m.consumers(d);
  if (cs.size() != 2 || m.uses(d) != 2) return false;
  Node* sq_node = nullptr;
  Node* div = nullptr;
  for (Node* c : cs) {
    if (c->op == OpType::Pow && c->inputs[0] == d && m.scalar(c->inputs[1], 2.0)) sq_node = c;
    else if (c->op == OpType::Mul && c->inputs[0] == d && c->inputs[1] == d) sq_node = c;
    else if (c->op == OpType::Div && c->inputs[0] == d) div = c;
  }
  if (!sq_node || !div) return false;
  Node* r2 = m.sole_consumer(sq_node->outputs[0], OpType::ReduceMean);
  if (!r2 || r2->attr_int("keepdims", 1) != 1) return false;
  std::vector<int64_t> axes2 = r2->attr_ints("axes");
  if (axes2.empty()) { axes2.resize(size_t(rank)); std::iota(axes2.begin(), axes2.end(), 0); }
  for (auto& a : axes2) a = a < 0 ? a + rank : a;
  std::sort(axes2.begin(), axes2.end());
  if (axes2 != axes) return false;
  Node* add = m.sole_consumer(r2->outputs[0], OpType::Add);
  double eps = 0;
  if (!add || !m.scalar_value(Matcher::other(*add, r2->outputs[0]), eps) || !(eps >= 0 && eps < 1)) return false;
  Node* sqrt = m.sole_consumer(add->outputs[0], OpType::Sqrt);
  if (!sqrt || m.uses(sqrt->outputs[0]) != 1 || div->inputs[1] != sqrt->outputs[0]) return false;
  const Shape& xs = m.shape(x);
  const Shape norm(xs.begin() + axis0, xs.end());
  auto is_param = [&](const std::string& w) { return m.g_.is_weight(w) && m.g_.weights.at(w).shape == norm; };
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
  for (Node* n : std::vector<Node*>{&r1, sub, sq_node, r2, add, sqrt, div, mul, badd})
    if (n && n != fin) m.kill(n);
  fin->name = scope_of(r1.name) + "/LayerNorm";
  fin->op = OpType::LayerNorm;
  fin->inputs = ins;
  fin->attrs = {{"axis", axis0}, {"epsilon", float(eps)}};
  return true;
}

}  // namespace

FuseStats fuse_patterns(ir::Graph& g) {
  FuseStats st;
  Matcher m(g);
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    if (m.dead_[i]) continue;
    Node& n = g.nodes[i];
    if (n.training_only) continue;
    if (match_layernorm(m, n)) ++st.layernorm;
    else if (match_gelu(m, n)) ++st.gelu;
  }
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    if (m.dead_[i] || g.nodes[i].training_only) continue;
    if (match_hardswish(m, g.nodes[i])) ++st.hardswish;
  }
  m.erase_dead();
  return st;
}

}  // namespace vilrt::onnx::detail
