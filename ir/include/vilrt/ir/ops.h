// vilrt/ir/ops.h — the op set and its one explicit table.
//
// Adding an op: (1) an enum entry here, (2) a row in ir/src/op_table.cpp (arity, attributes,
// shape inference, MACs), (3) a reference kernel in runtime/reference/src/kernel_table.cpp,
// (4) a test in tests/reference. Nothing registers itself; both tables are checked for
// completeness by tests.
// Thread-safety: the table is immutable static data.
#pragma once

#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "vilrt/ir/attr.h"
#include "vilrt/tensor.h"

namespace vilrt::ir {

enum class OpType {
  // dense
  Conv, BatchNorm, MatMul, Gemm,
  // activations (unary elementwise)
  Relu, HardSwish, HardSigmoid, Sigmoid, Gelu, Erf, Sqrt,
  // binary elementwise with numpy broadcasting
  Add, Sub, Mul, Div, Pow,
  // reductions and normalisation
  GlobalAveragePool, ReduceMean, Softmax, LayerNorm,
  // data movement
  Concat, Reshape, Transpose, Slice, Flatten, Resize,
  // no-ops at inference
  Dropout, Identity,
  // compiler-internal: fused/dedicated ops created by compiler passes (compiler/passes, see
  // docs/passes.md); never produced by frontends. Reference kernels define their semantics.
  FusedConv, SqueezeExcite, Eca, CoordAttention, GlobalQueryAttention, GateBlend,
  kCount  // keep last
};

struct Node;

struct AttrSpec {
  const char* name;
  AttrKind kind;
  bool required;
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

// Slice geometry after ONNX clamping, per input axis: first index, step, element count.
struct SliceDim { int64_t start, step, count; };
std::vector<SliceDim> slice_dims(const Node& n, const Shape& x);

// Numpy broadcasting of two shapes; throws InvalidModel when incompatible.
Shape broadcast_shapes(const Shape& a, const Shape& b);

}  // namespace vilrt::ir
