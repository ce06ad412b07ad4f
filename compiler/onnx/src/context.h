// Import state shared by the per-op importers (internal to vilrt_onnx).
//
// Every ONNX tensor name maps to a Value: a data tensor already in the IR graph (with its static
// shape), an import-time constant (initializer, Constant node, folded shape computation), or a
// poisoned value (its producer failed; consumers are skipped without a second error).
// Not thread-safe; one Context per import.
#pragma once

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>

#include "const.h"
#include "vilrt/error.h"
#include "vilrt/ir/graph.h"

namespace onnx {
class NodeProto;
class AttributeProto;
}  // namespace onnx

namespace vilrt::onnx::detail {

// Thrown by importers and checkers; the driver prefixes "node i 'name' (Op): ".
struct NodeError {
  ErrorCategory category;
  std::string msg;
};

template <typename... Args>
[[noreturn]] void unsupported(fmt::format_string<Args...> f, Args&&... args) {
  throw NodeError{ErrorCategory::Unsupported, fmt::format(f, std::forward<Args>(args)...)};
}
template <typename... Args>
[[noreturn]] void invalid(fmt::format_string<Args...> f, Args&&... args) {
  throw NodeError{ErrorCategory::InvalidModel, fmt::format(f, std::forward<Args>(args)...)};
}

struct Value {
  enum Kind { Data, Constant, Poisoned } kind = Poisoned;
  std::string ir;                     // IR tensor name (Data; or a Constant once materialised)
  Shape shape;                        // Data
  std::shared_ptr<const Const> c;     // Constant
};

class Context {
 public:
  explicit Context(ir::Graph& g) : g_(g) {}
  ir::Graph& graph() { return g_; }
  std::filesystem::path external_dir;  // for external data of Constant nodes; empty = none allowed

  void reserve_name(const std::string& n) { used_.insert(n); }
  // A tensor name unused by the model and by earlier calls, derived from `base`.
  std::string fresh(const std::string& base);

  const Value* find(const std::string& onnx_name) const;
  void set_data(const std::string& onnx_name, std::string ir_name, Shape shape);
  void set_const(const std::string& onnx_name, Const c);
  void poison(const std::string& onnx_name);

  // IR name of a data tensor; float constants become IR weights named after the ONNX tensor
  // (initializer names survive). Integer constants are rejected unless int_as_float.
  std::string materialize(const std::string& onnx_name, int input_index, bool int_as_float = false);

  // Adds an IR node, infers its output shape right away (errors become NodeError naming the field)
  // and returns the output's IR name. out_onnx: the ONNX tensor this defines ("" = internal).
  std::string emit(ir::OpType op, const std::string& name, std::vector<std::string> inputs, ir::Attrs attrs,
                   const std::string& out_onnx);
  const Shape& ir_shape(const std::string& ir_name) const;

 private:
  ir::Graph& g_;
  std::unordered_map<std::string, Value> values_;
  std::unordered_map<std::string, Shape> ir_shapes_;
  std::set<std::string> used_;
};

// One node being imported: accessors for inputs and attributes, all failing with NodeError.
class NodeCtx {
 public:
  NodeCtx(Context& ctx, const ::onnx::NodeProto& n, size_t index, int opset, std::string name);

  Context& ctx;
  const ::onnx::NodeProto& node;
  size_t index;
  int opset;
  std::string name;  // IR node name (ONNX name, or "<Op>_<index>" when empty)

  const std::string& op() const;
  size_t num_inputs() const;
  bool has_input(size_t k) const;           // present and non-empty
  const std::string& input(size_t k) const;  // "" when absent
  size_t num_outputs() const;
  const std::string& output(size_t k) const;
  bool output_used(size_t k) const;  // named (non-empty)

  const Value& value(size_t k) const;       // input k's value (invalid() when absent)
  bool is_const(size_t k) const;
  bool all_inputs_const() const;
  const Const& constant(size_t k) const;    // unsupported() unless input k is a constant
  std::vector<int64_t> const_ints(size_t k) const;
  std::vector<float> const_floats(size_t k) const;
  const Shape& shape(size_t k) const;       // data or constant shape
  std::string data(size_t k, bool int_as_float = false) const { return ctx.materialize(input(k), int(k), int_as_float); }

  // Attributes (ONNX defaults when absent).
  const ::onnx::AttributeProto* attr(const char* n) const;
  bool has_attr(const char* n) const { return attr(n) != nullptr; }
  int64_t attr_int(const char* n, int64_t def) const;
  float attr_float(const char* n, float def) const;
  std::string attr_string(const char* n, const std::string& def) const;
  std::vector<int64_t> attr_ints(const char* n, std::vector<int64_t> def = {}) const;
  std::vector<float> attr_floats(const char* n) const;

  // Emits one IR node defining output `k` (or an internal tensor with out_onnx == "").
  std::string emit(ir::OpType op, std::vector<std::string> inputs, ir::Attrs attrs = {}, int out = 0,
                   const std::string& suffix = "") const;
  void set_const(size_t out, Const c) const { ctx.set_const(output(out), std::move(c)); }
  // Output k is the same IR tensor as input j (Identity, Dropout, no-op Cast/Reshape).
  void alias(size_t out, size_t in) const;
};

}  // namespace vilrt::onnx::detail
