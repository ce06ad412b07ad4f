#include "vilrt/ir/stats.h"

#include <set>

namespace vilrt::ir {

ParamStats count_params(const Graph& g) {
  std::set<std::string> buffers;
  for (const auto& n : g.nodes)
    if (n.op == OpType::BatchNorm)
      for (size_t k : {size_t(3), size_t(4)})
        if (n.has_input(k)) buffers.insert(n.inputs[k]);
  ParamStats s;
  for (const auto& [nm, w] : g.weights) {
    if (buffers.count(nm)) continue;
    const int64_t n = numel(w.shape);
    s.total += n;
    s.by_part[nm.substr(0, nm.find('.'))] += n;
  }
  return s;
}

MacStats count_macs(const Graph& g) {
  MacStats m;
  for (const auto& n : g.nodes) {
    if (n.training_only) continue;
    const OpSchema& s = op_schema(n.op);
    if (!s.macs) continue;
    std::vector<std::optional<Shape>> ins;
    for (const auto& i : n.inputs) ins.emplace_back(i.empty() ? std::nullopt : std::optional<Shape>(g.shape_of(i)));
    std::vector<Shape> outs;
    for (const auto& o : n.outputs) outs.push_back(g.shape_of(o));
    const double v = s.macs(n, ins, outs);
    m.total += v;
    m.by_op[s.name] += v;
    if (n.op == OpType::Conv || n.op == OpType::Gemm || n.op == OpType::MatMul) m.conv_linear += v;
  }
  return m;
}

std::map<std::string, int64_t> op_histogram(const Graph& g, bool include_training_only) {
  std::map<std::string, int64_t> h;
  for (const auto& n : g.nodes)
    if (include_training_only || !n.training_only) ++h[op_name(n.op)];
  return h;
}

}  // namespace vilrt::ir
