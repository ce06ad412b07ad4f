#include "vilrt/ir/stats.h"

#include <set>

namespace vilrt::ir {

ParamStats count_params(const Graph& g) {
  // Parameters are the weights a layer learns: Conv/Gemm/MatMul operands, BatchNorm and LayerNorm
  // scale and bias. BatchNorm running statistics are buffers; scalars fed to elementwise ops
  // (e.g. an attention scale) are constants.
  std::set<std::string> params;
  for (const auto& n : g.nodes) {
    std::vector<size_t> slots;
    switch (n.op) {
      case OpType::Conv: case OpType::Gemm: slots = {1, 2}; break;
      case OpType::MatMul: slots = {0, 1}; break;
      case OpType::BatchNorm: case OpType::LayerNorm: slots = {1, 2}; break;
      default: break;
    }
    for (size_t k : slots)
      if (n.has_input(k) && g.is_weight(n.inputs[k])) params.insert(n.inputs[k]);
  }
  ParamStats s;
  for (const auto& nm : params) {
    const int64_t n = numel(g.weights.at(nm).shape);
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
