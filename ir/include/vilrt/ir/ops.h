// vilrt/ir/ops.h — the op set, derived from the one op table ir/include/vilrt/ir/ops.def.
//
// Adding an op: the checklist in docs/CONTRIBUTING.md ("Adding an op"). Every enum here (OpType,
// Activation, EwCode) and the schema rows (arity, attributes with defaults, shape inference, MACs in
// ir/src/op_table.cpp) expand ops.def; nothing registers itself. tests/ir checks the table's stored
// codes and its completeness (reference kernel, ONNX mapping, backend activations).
// Thread-safety: the table is immutable static data. Failure: lookups of names or attributes the
// table lacks throw vilrt::Error(Internal) naming the op and attribute.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "vilrt/ir/attr.h"
#include "vilrt/tensor.h"

namespace vilrt::ir {

enum class OpType {
#define VILRT_OP(Id, ...) Id,
#include "vilrt/ir/ops.def"
  kCount  // keep last
};

// Op flags (the flags column of ops.def).
enum OpFlag : unsigned { kUnary = 1, kBinary = 2, kInternal = 4, kPattern = 8 };

// Epilogue / element-wise activations; the values are stored in plan files (plan::Activation).
enum class Activation : uint8_t {
#define VILRT_ACTIVATION(Id, name, code, ...) Id = code,
#include "vilrt/ir/ops.def"
};
// Element-wise codes of the CPU and Vulkan element-wise kernels: every activation (same value) and
// the other unary, binary and ternary element-wise operations.
enum class EwCode : uint8_t {
#define VILRT_ACTIVATION(Id, name, code, ...) Id = code,
#define VILRT_ELTWISE(Id, name, code, ...) Id = code,
#include "vilrt/ir/ops.def"
};
inline constexpr int kEwFirstUnary = 16, kEwFirstBinary = 20, kEwFirstTernary = 30;

// The plan format version: the largest 'since' of the activation and kernel-kind rows.
inline constexpr uint32_t kPlanFormatVersion = [] {
  uint32_t v = 1;
#define VILRT_ACTIVATION(Id, name, code, since, ...) v = since > v ? since : v;
#define VILRT_KERNEL_KIND(Id, code, since, ...) v = since > v ? since : v;
#include "vilrt/ir/ops.def"
  return v;
}();

struct Node;

struct AttrSpec {
  const char* name;
  AttrKind kind;
  bool required;
  std::optional<AttrValue> def;  // nullopt: required, or derived from shapes (eca_pad)
};

// Shape inference: input shapes (nullopt for an omitted optional input) -> output shapes.
// Throws vilrt::Error(InvalidModel) with a message naming the field; the caller adds node context.
using InferFn = std::function<std::vector<Shape>(const Node&, const std::vector<std::optional<Shape>>&)>;
// Multiply-accumulates in the fvcore convention, given input and output shapes.
using MacFn = std::function<double(const Node&, const std::vector<std::optional<Shape>>&, const std::vector<Shape>&)>;

struct OpSchema {
  OpType type;
  const char* name;
  int min_inputs, max_inputs;
  int num_outputs;
  unsigned flags;    // OpFlag bits
  const char* onnx;  // the ONNX op imported as this op, or nullptr
  std::vector<AttrSpec> attrs;
  InferFn infer;
  MacFn macs;  // null = 0 MACs
};

const OpSchema& op_schema(OpType t);
const char* op_name(OpType t);
std::optional<OpType> op_from_name(std::string_view name);
const std::vector<OpSchema>& all_ops();

bool is_unary_elementwise(OpType t);
bool is_binary_elementwise(OpType t);

// Attribute defaults from the table. attr_spec throws Internal when op has no attribute `name`;
// attr_default also when that attribute has no default.
const AttrSpec& attr_spec(OpType op, std::string_view name);
const AttrValue& attr_default(OpType op, std::string_view name);
// The attribute's value in `a`, else its table default; Internal when neither exists or the stored
// value has another type (ints are accepted for floats).
int64_t attr_int(OpType op, const Attrs& a, std::string_view name);
float attr_float(OpType op, const Attrs& a, std::string_view name);
std::string attr_string(OpType op, const Attrs& a, std::string_view name);
int64_t attr_int(const Node& n, std::string_view name);
float attr_float(const Node& n, std::string_view name);
std::string attr_string(const Node& n, std::string_view name);
// Eca's channel padding: attribute 'pad', else (k - 1) / 2 for a kernel of k taps.
int64_t eca_pad(const Attrs& a, int64_t k);

// ---- activations (the VILRT_ACTIVATION rows) ----
struct ActivationInfo {
  Activation act;
  const char* id;           // the enumerator ("GeluTanh")
  const char* name;         // IR spelling ("relu", "gelu_tanh")
  OpType op;                // the IR op computing it (Identity for None)
  const char* select_attr;  // with select_value: tells apart activations of one op; may be null
  const char* select_value;
  bool cpu, vulkan;         // implemented by the backend (false: marked unsupported there)
};
const std::vector<ActivationInfo>& all_activations();
const ActivationInfo& activation_info(Activation a);  // Internal on a value outside the table
bool is_valid_activation(unsigned value);
const char* activation_name(Activation a);
std::optional<Activation> activation_from_name(std::string_view name);
// The activation named by string attribute `field` of a fused op (or its table default);
// InvalidModel naming the field and value when the name is not an activation.
Activation activation_attr(OpType op, const Attrs& a, std::string_view field);
// The activation an op computes (Relu -> Relu, Gelu + approximate=tanh -> GeluTanh), or nullopt.
std::optional<Activation> activation_of(OpType op, const Attrs& a);
std::optional<Activation> activation_of(const Node& n);

// ---- element-wise codes ----
struct EltwiseInfo {
  EwCode code;
  const char* name;
  std::optional<OpType> op;
};
// Every element-wise code: activations first, then the VILRT_ELTWISE rows.
const std::vector<EltwiseInfo>& all_eltwise();
// The element-wise code of a unary / binary / gate-blend op with these attributes, or nullopt.
std::optional<EwCode> eltwise_code(OpType op, const Attrs& a);
// Whether op runs as an element-wise kernel (some attributes of it have an element-wise code).
bool is_eltwise_op(OpType op);
inline bool is_activation_code(EwCode c) { return int(c) < kEwFirstUnary; }

// Slice geometry after ONNX clamping, per input axis: first index, step, element count.
struct SliceDim { int64_t start, step, count; };
std::vector<SliceDim> slice_dims(const Node& n, const Shape& x);

// Numpy broadcasting of two shapes; throws InvalidModel when incompatible.
Shape broadcast_shapes(const Shape& a, const Shape& b);

}  // namespace vilrt::ir
