#include "passes.h"

#include <algorithm>
#include <set>
#include <unordered_map>

#include "const.h"
#include "vilrt/compiler/passes.h"

namespace vilrt::onnx::detail {

using ir::OpType;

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

// "/rgb/stage0/act/Mul" -> "/rgb/stage0/act": the node's PyTorch module scope.
std::string scope_of(const std::string& name) {
  const size_t p = name.rfind('/');
  return p == std::string::npos || p == 0 ? name : name.substr(0, p);
}

}  // namespace

void clean_up(ir::Graph& g, bool fold_constants, bool fuse_patterns) {
  compiler::PassContext ctx;  // the import keeps no rewrite log
  if (fold_constants) {
    compiler::FoldOptions fo;
    fo.max_elements = kMaxConstElements;
    fo.max_macs = 1e9;
    fo.fold_graph_outputs = true;
    compiler::fold_constants(g, ctx, fo);
  }
  if (fuse_patterns) {
    ir::infer_shapes(g);
    compiler::CanonicalizeOptions co;
    co.name_fused = [](const std::string& scope, OpType op) { return scope_of(scope) + "/" + ir::op_name(op); };
    // Counts by pattern: these three always (0 included), any other pattern when it matched.
    std::map<std::string, int> n{{"layernorm", 0}, {"gelu", 0}, {"hardswish", 0}};
    compiler::canonicalize_ops(g, ctx, co, &n);
    for (const auto& [pattern, count] : n) g.metadata["onnx.fused." + pattern] = std::to_string(count);
  }
  compiler::remove_unreachable(g, ctx);
}

}  // namespace vilrt::onnx::detail
