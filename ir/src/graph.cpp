#include "vilrt/ir/graph.h"

#include <algorithm>
#include <set>
#include <unordered_map>

#include "vilrt/error.h"

namespace vilrt::ir {

const char* to_string(DType d) {
  switch (d) {
    case DType::F32: return "float32";
    case DType::F16: return "float16";
    case DType::I32: return "int32";
    case DType::I64: return "int64";
  }
  return "?";
}

namespace {
std::string owner_of(const Node& n) { return fmt::format("node '{}' ({})", n.name, op_name(n.op)); }
}  // namespace

int64_t Node::attr_int(const std::string& k, int64_t def) const { return typed_attr(attrs, k, owner_of(*this), def); }
float Node::attr_float(const std::string& k, float def) const { return typed_attr(attrs, k, owner_of(*this), def); }
std::vector<int64_t> Node::attr_ints(const std::string& k, std::vector<int64_t> def) const {
  return typed_attr(attrs, k, owner_of(*this), std::move(def));
}
std::vector<float> Node::attr_floats(const std::string& k, std::vector<float> def) const {
  return typed_attr(attrs, k, owner_of(*this), std::move(def));
}
std::string Node::attr_string(const std::string& k, std::string def) const { return typed_attr(attrs, k, owner_of(*this), std::move(def)); }

std::string node_context(size_t index, const Node& n) {
  return fmt::format("node {} '{}' ({})", index, n.name, size_t(n.op) < size_t(OpType::kCount) ? op_name(n.op) : "?");
}

void Graph::add_input(const std::string& nm, Shape shape) { inputs.push_back({nm, DType::F32, std::move(shape)}); }

const std::string& Graph::add_weight(const std::string& nm, Tensor value) {
  auto [it, inserted] = weights.emplace(nm, std::move(value));
  if (!inserted) fail(ErrorCategory::InvalidModel, "weight '{}' added twice", nm);
  return it->first;
}

const std::string& Graph::add_node(OpType op, const std::string& nm, std::vector<std::string> ins, Attrs attrs,
                                   std::vector<std::string> outs) {
  if (outs.empty()) {
    const int n = op_schema(op).num_outputs;
    for (int i = 0; i < n; ++i) outs.push_back(i == 0 ? nm : nm + ":" + std::to_string(i));
  }
  Node n;
  n.name = nm;
  n.op = op;
  n.inputs = std::move(ins);
  n.outputs = std::move(outs);
  n.attrs = std::move(attrs);
  nodes.push_back(std::move(n));
  return nodes.back().outputs.front();
}

bool Graph::is_input(const std::string& t) const {
  return std::any_of(inputs.begin(), inputs.end(), [&](const TensorInfo& i) { return i.name == t; });
}

const TensorInfo& Graph::value(const std::string& t) const {
  auto it = values.find(t);
  if (it == values.end()) fail(ErrorCategory::Internal, "tensor '{}' has no inferred shape (run infer_shapes)", t);
  return it->second;
}

int64_t Graph::producer_of(const std::string& t) const {
  for (size_t i = 0; i < nodes.size(); ++i)
    for (const auto& o : nodes[i].outputs)
      if (o == t) return int64_t(i);
  return -1;
}

std::vector<size_t> Graph::consumers_of(const std::string& t) const {
  std::vector<size_t> r;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (std::find(nodes[i].inputs.begin(), nodes[i].inputs.end(), t) != nodes[i].inputs.end()) r.push_back(i);
  return r;
}

void topo_sort(Graph& g) {
  std::unordered_map<std::string, size_t> producer;
  for (size_t i = 0; i < g.nodes.size(); ++i)
    for (const auto& o : g.nodes[i].outputs) producer.emplace(o, i);
  std::set<std::string> available;
  for (const auto& in : g.inputs) available.insert(in.name);
  for (const auto& [nm, w] : g.weights) available.insert(nm);
  // Kahn's algorithm, always taking the lowest-index ready node: stable.
  const size_t n = g.nodes.size();
  std::vector<size_t> missing(n, 0);
  std::vector<std::vector<size_t>> users(n);
  for (size_t i = 0; i < n; ++i) {
    for (const auto& in : g.nodes[i].inputs) {
      if (in.empty() || available.count(in)) continue;
      auto it = producer.find(in);
      if (it == producer.end())
        fail(ErrorCategory::InvalidModel, "{}: input '{}' is not a graph input, a weight, or any node's output",
             node_context(i, g.nodes[i]), in);
      ++missing[i];
      users[it->second].push_back(i);
    }
  }
  std::set<size_t> ready;
  for (size_t i = 0; i < n; ++i)
    if (!missing[i]) ready.insert(i);
  std::vector<size_t> order;
  while (!ready.empty()) {
    const size_t i = *ready.begin();
    ready.erase(ready.begin());
    order.push_back(i);
    for (size_t u : users[i])
      if (--missing[u] == 0) ready.insert(u);
  }
  if (order.size() != n) {
    for (size_t i = 0; i < n; ++i)
      if (missing[i]) fail(ErrorCategory::InvalidModel, "{}: is part of a cycle", node_context(i, g.nodes[i]));
  }
  std::vector<Node> sorted;
  sorted.reserve(n);
  for (size_t i : order) sorted.push_back(std::move(g.nodes[i]));
  g.nodes = std::move(sorted);
}

void infer_shapes(Graph& g) {
  g.values.clear();
  for (const auto& in : g.inputs) g.values[in.name] = in;
  for (const auto& [nm, w] : g.weights) g.values[nm] = {nm, DType::F32, w.shape};
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    const Node& n = g.nodes[i];
    const OpSchema& s = op_schema(n.op);
    std::vector<std::optional<Shape>> ins;
    for (size_t k = 0; k < n.inputs.size(); ++k) {
      if (n.inputs[k].empty()) { ins.emplace_back(std::nullopt); continue; }
      auto it = g.values.find(n.inputs[k]);
      if (it == g.values.end())
        fail(ErrorCategory::InvalidModel, "{}: input {} '{}' is used before it is produced", node_context(i, n), k,
             n.inputs[k]);
      ins.emplace_back(it->second.shape);
    }
    std::vector<Shape> outs;
    try {
      outs = s.infer(n, ins);
    } catch (const Error& e) {
      fail(ErrorCategory::InvalidModel, "{}: {}", node_context(i, n), e.message());
    }
    if (outs.size() != n.outputs.size())
      fail(ErrorCategory::InvalidModel, "{}: has {} outputs, op produces {}", node_context(i, n), n.outputs.size(),
           outs.size());
    for (size_t k = 0; k < outs.size(); ++k) g.values[n.outputs[k]] = {n.outputs[k], DType::F32, outs[k]};
  }
}

void verify(Graph& g) {
  if (g.ir_version > kIrVersion)
    fail(ErrorCategory::InvalidModel, "ir_version {} is newer than this build supports ({})", g.ir_version, kIrVersion);
  std::set<std::string> defined;
  for (size_t i = 0; i < g.inputs.size(); ++i) {
    const auto& in = g.inputs[i];
    if (in.name.empty()) fail(ErrorCategory::InvalidModel, "graph input {} has an empty name", i);
    if (!defined.insert(in.name).second) fail(ErrorCategory::InvalidModel, "graph input '{}' is declared twice", in.name);
    for (int64_t d : in.shape)
      if (d < 1) fail(ErrorCategory::InvalidModel, "graph input '{}' has non-static or invalid shape {}", in.name, shape_str(in.shape));
  }
  for (const auto& [nm, w] : g.weights) {
    if (nm.empty()) fail(ErrorCategory::InvalidModel, "a weight has an empty name");
    if (!defined.insert(nm).second) fail(ErrorCategory::InvalidModel, "weight '{}' has the name of a graph input", nm);
    for (int64_t d : w.shape)
      if (d < 0) fail(ErrorCategory::InvalidModel, "weight '{}' has invalid shape {}", nm, shape_str(w.shape));
    if (int64_t(w.data.size()) != numel(w.shape))
      fail(ErrorCategory::InvalidModel, "weight '{}': shape {} needs {} values, data has {}", nm, shape_str(w.shape),
           numel(w.shape), w.data.size());
  }
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    const Node& n = g.nodes[i];
    if (size_t(n.op) >= size_t(OpType::kCount)) fail(ErrorCategory::InvalidModel, "node {} '{}': unknown op", i, n.name);
    const OpSchema& s = op_schema(n.op);
    const int ni = int(n.inputs.size());
    if (ni < s.min_inputs || ni > s.max_inputs)
      fail(ErrorCategory::InvalidModel, "{}: has {} inputs, {} takes {}..{}", node_context(i, n), ni, s.name, s.min_inputs,
           s.max_inputs);
    for (int k = 0; k < s.min_inputs; ++k)
      if (n.inputs[size_t(k)].empty())
        fail(ErrorCategory::InvalidModel, "{}: required input {} is empty", node_context(i, n), k);
    if (int(n.outputs.size()) != s.num_outputs)
      fail(ErrorCategory::InvalidModel, "{}: has {} outputs, {} produces {}", node_context(i, n), n.outputs.size(), s.name,
           s.num_outputs);
    for (const auto& kv : n.attrs) {
      const std::string& k = kv.first;  // (not a structured binding: clang < 16 cannot capture those)
      const AttrValue& v = kv.second;
      auto spec = std::find_if(s.attrs.begin(), s.attrs.end(), [&](const AttrSpec& a) { return k == a.name; });
      if (spec == s.attrs.end()) fail(ErrorCategory::InvalidModel, "{}: unknown attribute '{}'", node_context(i, n), k);
      if (spec->kind != kind_of(v))
        fail(ErrorCategory::InvalidModel, "{}: attribute '{}' has kind {}, expected {}", node_context(i, n), k,
             to_string(kind_of(v)), to_string(spec->kind));
    }
    for (const auto& a : s.attrs)
      if (a.required && !n.has_attr(a.name))
        fail(ErrorCategory::InvalidModel, "{}: required attribute '{}' is missing", node_context(i, n), a.name);
    for (const auto& o : n.outputs) {
      if (o.empty()) fail(ErrorCategory::InvalidModel, "{}: has an output with an empty name", node_context(i, n));
      if (!defined.insert(o).second)
        fail(ErrorCategory::InvalidModel, "{}: output '{}' is already produced by a graph input, weight or another node",
             node_context(i, n), o);
    }
  }
  topo_sort(g);  // dangling inputs and cycles
  // Training-only nodes may feed only training-only nodes and training outputs.
  std::set<std::string> training_tensors;
  for (const auto& n : g.nodes)
    if (n.training_only) training_tensors.insert(n.outputs.begin(), n.outputs.end());
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    const Node& n = g.nodes[i];
    if (n.training_only) continue;
    for (const auto& in : n.inputs)
      if (training_tensors.count(in))
        fail(ErrorCategory::InvalidModel, "{}: inference node consumes '{}', the output of a training-only node",
             node_context(i, n), in);
  }
  if (g.outputs.empty()) fail(ErrorCategory::InvalidModel, "graph has no outputs");
  std::set<std::string> outs;
  for (const auto& o : g.outputs) {
    if (!defined.count(o)) fail(ErrorCategory::InvalidModel, "graph output '{}' is not produced by any node", o);
    if (training_tensors.count(o))
      fail(ErrorCategory::InvalidModel, "graph output '{}' comes from a training-only node (list it in training_outputs)", o);
    if (!outs.insert(o).second) fail(ErrorCategory::InvalidModel, "graph output '{}' is listed twice", o);
  }
  for (const auto& o : g.training_outputs)
    if (!defined.count(o)) fail(ErrorCategory::InvalidModel, "training output '{}' is not produced by any node", o);
  infer_shapes(g);
}

}  // namespace vilrt::ir
