// vilrt/ir/graph.h — the in-memory model graph.
//
// A Graph owns its nodes and weights (value semantics). It is built by frontends (the LiteViLNet
// builder, the ONNX importer), rewritten by compiler passes, and executed by the reference executor.
// Tensors are named; every tensor is a graph input, a weight, or the output of exactly one node.
// Thread-safety: none for mutation; a const Graph may be read from many threads.
// Failure: verify()/topo_sort()/infer_shapes() throw vilrt::Error(InvalidModel) naming the node
// index, node name, op and field at fault.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vilrt/ir/attr.h"
#include "vilrt/ir/ops.h"
#include "vilrt/tensor.h"

namespace vilrt::ir {

inline constexpr uint32_t kIrVersion = 1;

enum class DType { F32, F16, I32, I64 };
const char* to_string(DType d);

struct TensorInfo {
  std::string name;
  DType dtype = DType::F32;
  Shape shape;
};

struct Node {
  std::string name;
  OpType op = OpType::Identity;
  std::vector<std::string> inputs;   // "" marks an omitted optional input
  std::vector<std::string> outputs;
  Attrs attrs;
  bool training_only = false;        // e.g. aux heads: kept in the file, skipped at inference

  bool has_input(size_t i) const { return i < inputs.size() && !inputs[i].empty(); }
  bool has_attr(const std::string& k) const { return attrs.count(k) != 0; }
  int64_t attr_int(const std::string& k, int64_t def) const;
  float attr_float(const std::string& k, float def) const;
  std::vector<int64_t> attr_ints(const std::string& k, std::vector<int64_t> def = {}) const;
  std::vector<float> attr_floats(const std::string& k, std::vector<float> def = {}) const;
  std::string attr_string(const std::string& k, std::string def = {}) const;
};

// "node 12 'msfm.0.reduce' (Conv)"
std::string node_context(size_t index, const Node& n);

class Graph {
 public:
  uint32_t ir_version = kIrVersion;
  std::string name;
  std::string producer;
  std::map<std::string, std::string> metadata;
  std::vector<TensorInfo> inputs;
  std::vector<std::string> outputs;
  std::vector<std::string> training_outputs;
  std::vector<Node> nodes;
  std::map<std::string, Tensor> weights;
  // Shapes of every tensor (inputs, weights, node outputs); filled by infer_shapes().
  std::map<std::string, TensorInfo> values;

  // ---- building ----
  void add_input(const std::string& name, Shape shape);
  const std::string& add_weight(const std::string& name, Tensor value);
  // Adds a node; returns its first output name. Outputs default to {name} (or name:i for i>0).
  const std::string& add_node(OpType op, const std::string& name, std::vector<std::string> inputs,
                              Attrs attrs = {}, std::vector<std::string> outputs = {});
  void add_output(const std::string& name) { outputs.push_back(name); }

  // ---- queries ----
  bool is_weight(const std::string& t) const { return weights.count(t) != 0; }
  bool is_input(const std::string& t) const;
  const TensorInfo& value(const std::string& t) const;  // after infer_shapes(); throws if unknown
  const Shape& shape_of(const std::string& t) const { return value(t).shape; }
  // Index of the node producing t, or -1 for inputs/weights/unknown.
  int64_t producer_of(const std::string& t) const;
  // Node indices that consume t.
  std::vector<size_t> consumers_of(const std::string& t) const;
};

// Orders nodes so that every node follows its producers (stable: keeps the existing order where it
// can). Throws InvalidModel naming a node on a cycle, or a node with an input nobody produces.
void topo_sort(Graph& g);

// Infers every tensor's shape into g.values; nodes must be topologically ordered.
void infer_shapes(Graph& g);

// Full semantic verification: op arity and attributes, single producers, dangling tensors,
// cycles, weight sizes, outputs produced, training-only consistency, shapes. Calls infer_shapes.
void verify(Graph& g);

}  // namespace vilrt::ir
