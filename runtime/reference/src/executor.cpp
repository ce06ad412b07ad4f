#include "vilrt/reference/executor.h"

#include <unordered_map>

#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::ref {

Executor::Executor(const ir::Graph& g, ExecOptions opts) : g_(g), opts_(opts) {}

std::map<std::string, Tensor> Executor::run(const std::map<std::string, Tensor>& inputs) const {
  for (const auto& [name, t] : inputs)
    if (!g_.is_input(name)) {
      std::string known;
      for (const auto& i : g_.inputs) known += (known.empty() ? "" : ", ") + i.name;
      fail(ErrorCategory::InvalidArgument, "'{}' is not an input of the model (inputs: {})", name, known);
    }
  std::unordered_map<std::string, Tensor> live;
  for (const auto& in : g_.inputs) {
    auto it = inputs.find(in.name);
    if (it == inputs.end()) fail(ErrorCategory::InvalidArgument, "input '{}' ({}) was not given", in.name, shape_str(in.shape));
    if (it->second.shape != in.shape)
      fail(ErrorCategory::InvalidArgument, "input '{}' has shape {}, the model expects {}", in.name,
           shape_str(it->second.shape), shape_str(in.shape));
    if (int64_t(it->second.data.size()) != numel(in.shape))
      fail(ErrorCategory::InvalidArgument, "input '{}' holds {} values for shape {}", in.name, it->second.data.size(), shape_str(in.shape));
    live[in.name] = it->second;
  }
  // Remaining uses of each tensor, so intermediates are freed after their last consumer.
  std::unordered_map<std::string, int> uses;
  for (const auto& n : g_.nodes)
    if (opts_.run_training_only || !n.training_only)
      for (const auto& i : n.inputs) ++uses[i];
  std::map<std::string, Tensor> result;
  auto is_output = [&](const std::string& t) {
    for (const auto& o : g_.outputs) if (o == t) return true;
    if (opts_.run_training_only) for (const auto& o : g_.training_outputs) if (o == t) return true;
    return false;
  };
  for (size_t i = 0; i < g_.nodes.size(); ++i) {
    const auto& n = g_.nodes[i];
    if (n.training_only && !opts_.run_training_only) continue;
    std::vector<const Tensor*> ins;
    for (const auto& name : n.inputs) {
      if (name.empty()) { ins.push_back(nullptr); continue; }
      if (auto w = g_.weights.find(name); w != g_.weights.end()) { ins.push_back(&w->second); continue; }
      auto it = live.find(name);
      if (it == live.end()) fail(ErrorCategory::Internal, "{}: input '{}' not computed", ir::node_context(i, n), name);
      ins.push_back(&it->second);
    }
    std::vector<Tensor> outs;
    try {
      outs = run_node(n, ins);
    } catch (const Error& e) {
      fail(e.category(), "{}: {}", ir::node_context(i, n), e.message());
    }
    for (const auto& name : n.inputs) {
      if (name.empty() || g_.is_weight(name)) continue;
      if (--uses[name] == 0 && !opts_.keep_intermediates && !is_output(name)) live.erase(name);
    }
    for (size_t k = 0; k < outs.size(); ++k) live[n.outputs[k]] = std::move(outs[k]);
  }
  if (opts_.keep_intermediates) {
    for (auto& [k, v] : live) result[k] = std::move(v);
    return result;
  }
  for (const auto& o : g_.outputs) result[o] = live.at(o);
  if (opts_.run_training_only)
    for (const auto& o : g_.training_outputs) result[o] = live.at(o);
  return result;
}

}  // namespace vilrt::ref
