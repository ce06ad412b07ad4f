#include "graph_util.h"

#include <algorithm>
#include <cmath>

#include "vilrt/error.h"

namespace vilrt::compiler {

void PassContext::absorb(const std::string& keeper, const std::string& absorbed) {
  if (keeper == absorbed) return;
  auto& k = origins[keeper];
  if (k.empty()) k.push_back(keeper);
  auto it = origins.find(absorbed);
  if (it != origins.end()) {
    auto src = std::move(it->second);
    origins.erase(it);
    for (auto& s : src)
      if (std::find(origins[keeper].begin(), origins[keeper].end(), s) == origins[keeper].end()) origins[keeper].push_back(s);
  } else if (std::find(k.begin(), k.end(), absorbed) == k.end()) {
    k.push_back(absorbed);
  }
}

std::vector<std::string> PassContext::origins_of(const std::string& node) const {
  auto it = origins.find(node);
  if (it == origins.end() || it->second.empty()) return {node};
  return it->second;
}

}  // namespace vilrt::compiler

namespace vilrt::compiler::detail {

Index::Index(const ir::Graph& graph) : g(graph) {
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    for (const auto& o : g.nodes[i].outputs) producer[o] = i;
    for (const auto& in : g.nodes[i].inputs)
      if (!in.empty()) consumers[in].push_back(i);
  }
  outputs.insert(g.outputs.begin(), g.outputs.end());
  outputs.insert(g.training_outputs.begin(), g.training_outputs.end());
}

const ir::Node* Index::prod(const std::string& t) const {
  auto it = producer.find(t);
  return it == producer.end() ? nullptr : &g.nodes[it->second];
}

const ir::Node* Index::prod(const std::string& t, ir::OpType op) const {
  const ir::Node* n = prod(t);
  return n && n->op == op ? n : nullptr;
}

int64_t Index::prod_index(const std::string& t) const {
  auto it = producer.find(t);
  return it == producer.end() ? -1 : int64_t(it->second);
}

size_t Index::uses(const std::string& t) const {
  auto it = consumers.find(t);
  return it == consumers.end() ? 0 : it->second.size();
}

bool scalar_weight(const ir::Graph& g, const std::string& t, float* v) {
  auto it = g.weights.find(t);
  if (it == g.weights.end() || it->second.data.size() != 1) return false;
  *v = it->second.data[0];
  return true;
}

std::string fresh_weight(const ir::Graph& g, const std::string& base) {
  if (!g.weights.count(base) && !g.is_input(base)) return base;
  for (int i = 1;; ++i) {
    std::string n = base + "." + std::to_string(i);
    if (!g.weights.count(n) && !g.is_input(n)) return n;
  }
}

std::string fresh_node_name(const ir::Graph& g, const std::string& base) {
  auto used = [&](const std::string& n) {
    return std::any_of(g.nodes.begin(), g.nodes.end(), [&](const ir::Node& x) { return x.name == n; });
  };
  if (!used(base)) return base;
  for (int i = 1;; ++i) {
    std::string n = base + "#" + std::to_string(i);
    if (!used(n)) return n;
  }
}

std::string common_prefix(const std::vector<std::string>& names) {
  if (names.empty()) return {};
  std::string p = names[0];
  for (const auto& n : names) {
    size_t k = 0;
    while (k < p.size() && k < n.size() && p[k] == n[k]) ++k;
    p.resize(k);
  }
  // cut back to a whole '.'-component shared by all
  bool whole = true;
  for (const auto& n : names) whole &= n.size() == p.size() || n[p.size()] == '.';
  if (!whole) {
    const size_t dot = p.rfind('.');
    p = dot == std::string::npos ? std::string() : p.substr(0, dot);
  }
  if (!p.empty() && p.back() == '.') p.pop_back();
  return p.empty() ? names.back() : p;
}

void rename_uses(ir::Graph& g, const std::string& from, const std::string& to) {
  for (auto& n : g.nodes)
    for (auto& in : n.inputs)
      if (in == from) in = to;
}

void compact(ir::Graph& g, const std::vector<bool>& dead) {
  std::vector<ir::Node> keep;
  keep.reserve(g.nodes.size());
  for (size_t i = 0; i < g.nodes.size(); ++i)
    if (i >= dead.size() || !dead[i]) keep.push_back(std::move(g.nodes[i]));
  g.nodes = std::move(keep);
  ir::topo_sort(g);
  ir::infer_shapes(g);
}

size_t sweep(ir::Graph& g) {
  size_t removed = 0;
  while (true) {
    std::set<std::string> used(g.outputs.begin(), g.outputs.end());
    used.insert(g.training_outputs.begin(), g.training_outputs.end());
    for (const auto& n : g.nodes) used.insert(n.inputs.begin(), n.inputs.end());
    std::vector<ir::Node> keep;
    for (auto& n : g.nodes) {
      const bool live = std::any_of(n.outputs.begin(), n.outputs.end(), [&](const std::string& o) { return used.count(o) != 0; });
      if (live) keep.push_back(std::move(n));
    }
    const size_t gone = g.nodes.size() - keep.size();
    g.nodes = std::move(keep);
    removed += gone;
    if (gone == 0) break;
  }
  ir::topo_sort(g);
  ir::infer_shapes(g);
  return removed;
}

std::string through_reshapes(const Index& ix, const std::string& t, std::vector<size_t>* chain) {
  std::string cur = t;
  while (true) {
    const ir::Node* n = ix.prod(cur);
    if (!n || (n->op != ir::OpType::Reshape && n->op != ir::OpType::Flatten)) return cur;
    if (cur != t && !ix.single_use(cur)) return cur;
    if (chain) chain->push_back(size_t(ix.prod_index(cur)));
    cur = n->inputs[0];
  }
}

}  // namespace vilrt::compiler::detail
