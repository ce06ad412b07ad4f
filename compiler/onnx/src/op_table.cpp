// The ONNX op table: one row per op type. Keep docs/onnx.md's support table in step with it
// (tests/onnx checks that every row is documented).
#include "op_table.h"

#include "ops.h"

namespace vilrt::onnx::detail {

const std::vector<OpEntry>& op_table() {
  static const std::vector<OpEntry> t = {
      // compute
      {"Conv", 1, {"auto_pad", "dilations", "group", "kernel_shape", "pads", "strides"}, check_conv, import_conv,
       "1-D and 2-D; auto_pad NOTSET or VALID"},
      {"BatchNormalization", 1, {"epsilon", "momentum", "spatial", "training_mode"}, check_batchnorm, import_batchnorm,
       "inference only (training_mode 0, one output); kept as IR BatchNorm"},
      {"Gemm", 1, {"alpha", "beta", "transA", "transB"}, nullptr, import_gemm, "2-D A and B; transA as an explicit transpose of A"},
      {"MatMul", 1, {}, nullptr, import_matmul, "numpy broadcasting of batch dims"},
      {"Einsum", 12, {"equation"}, nullptr, import_einsum,
       "one or two inputs, no ellipsis: a contraction as Transpose/Reshape/MatMul, one input: a permutation"},
      {"Clip", 1, {"min", "max"}, nullptr, import_clip,
       "constant bounds (inputs, or attributes min/max); [0, inf) as Relu, else via HardSigmoid"},
      {"Relu", 1, {}, nullptr, import_unary, ""},
      {"Sigmoid", 1, {}, nullptr, import_unary, ""},
      {"Erf", 1, {}, nullptr, import_unary, "Div/Erf/Add/Mul/Mul is recognised as GELU"},
      {"Sqrt", 1, {}, nullptr, import_unary, ""},
      {"HardSigmoid", 1, {"alpha", "beta"}, nullptr, import_unary, "HardSigmoid(alpha=1/6)·x is recognised as HardSwish"},
      {"HardSwish", 14, {}, nullptr, import_unary, ""},
      {"Neg", 1, {}, nullptr, import_unary, "data: as Mul by -1"},
      {"Reciprocal", 1, {}, nullptr, import_unary, "data: as Div"},
      {"Add", 1, {}, nullptr, import_binary, "numpy broadcasting"},
      {"Sub", 1, {}, nullptr, import_binary, "numpy broadcasting"},
      {"Mul", 1, {}, nullptr, import_binary, "numpy broadcasting"},
      {"Div", 1, {}, nullptr, import_binary, "numpy broadcasting; integer division truncates (constants)"},
      {"Pow", 1, {}, nullptr, import_binary, "numpy broadcasting; integer exponent allowed"},
      {"ReduceMean", 1, {"axes", "keepdims", "noop_with_empty_axes"}, check_reduce_mean, import_reduce_mean, ""},
      {"GlobalAveragePool", 1, {}, nullptr, import_global_avg_pool, "rank >= 3"},
      {"Softmax", 1, {"axis"}, nullptr, import_softmax, "opset < 13: 2-D coercion lowered to Reshape/Softmax/Reshape"},
      {"LayerNormalization", 17, {"axis", "epsilon", "stash_type"}, check_layernorm, import_layernorm,
       "output 0 only; stash_type 1"},
      {"Dropout", 1, {"ratio", "seed"}, check_dropout, import_dropout, "inference: identity; mask output unsupported"},
      {"Identity", 1, {}, nullptr, import_identity, "aliased away"},
      // data movement
      {"Concat", 1, {"axis"}, nullptr, import_concat, ""},
      {"Reshape", 5, {"allowzero"}, nullptr, import_reshape, "shape must be constant (folded at import)"},
      {"Flatten", 1, {"axis"}, nullptr, import_flatten, "as IR Reshape"},
      {"Transpose", 1, {"perm"}, nullptr, import_transpose, ""},
      {"Slice", 10, {}, nullptr, import_slice, "starts/ends/axes/steps must be constant"},
      {"Split", 1, {"axis", "split", "num_outputs"}, nullptr, import_split, "as one IR Slice per output; split sizes constant"},
      {"Squeeze", 1, {"axes"}, nullptr, import_squeeze, "as IR Reshape; axes constant"},
      {"Unsqueeze", 1, {"axes"}, nullptr, import_unsqueeze, "as IR Reshape; axes constant"},
      {"Resize", 11, {"mode", "coordinate_transformation_mode", "nearest_mode", "cubic_coeff_a", "exclude_outside",
                      "extrapolation_value", "antialias", "axes", "keep_aspect_ratio_policy"},
       check_resize, import_resize,
       "4-D; linear or nearest; half_pixel, pytorch_half_pixel, align_corners, asymmetric; constant scales or sizes "
       "(N and C unscaled)"},
      // constants and shape computations (folded at import)
      {"Constant", 1, {"value", "value_float", "value_floats", "value_int", "value_ints", "sparse_value", "value_string",
                       "value_strings"},
       check_constant, import_constant, "no sparse or string values"},
      {"Shape", 1, {"start", "end"}, nullptr, import_shape, "folded (all shapes are static)"},
      {"Size", 1, {}, nullptr, import_size, "folded"},
      {"Gather", 1, {"axis"}, nullptr, import_gather,
       "constants: folded; data: constant scalar index or contiguous 1-D range (as Slice)"},
      {"Cast", 1, {"to"}, nullptr, import_cast, "constants: folded; data: to float32 only"},
      {"ConstantOfShape", 9, {"value"}, nullptr, import_constant_of_shape, "folded"},
      {"Range", 11, {}, nullptr, import_range, "constants only"},
      {"Expand", 8, {}, nullptr, import_expand, "constant shape; data: as Add of zeros (broadcast)"},
      {"Where", 9, {}, nullptr, import_where, "constants only"},
      {"Equal", 1, {}, nullptr, import_binary, "constants only"},
      {"Less", 1, {}, nullptr, import_binary, "constants only"},
      {"Greater", 1, {}, nullptr, import_binary, "constants only"},
      {"Min", 1, {}, nullptr, import_binary, "constants only, 2 inputs"},
      {"Max", 1, {}, nullptr, import_binary, "constants only, 2 inputs"},
      {"Mod", 10, {"fmod"}, nullptr, import_binary, "constants only"},
      {"And", 1, {}, nullptr, import_binary, "constants only"},
      {"Or", 1, {}, nullptr, import_binary, "constants only"},
      {"Not", 1, {}, nullptr, import_unary, "constants only"},
      {"Abs", 1, {}, nullptr, import_unary, "constants only"},
      {"Floor", 1, {}, nullptr, import_unary, "constants only"},
      {"Ceil", 1, {}, nullptr, import_unary, "constants only"},
      {"Exp", 1, {}, nullptr, import_unary, "constants only"},
      {"Log", 1, {}, nullptr, import_unary, "constants only"},
  };
  return t;
}

const OpEntry* find_op(const std::string& op_type) {
  for (const auto& e : op_table())
    if (op_type == e.op) return &e;
  return nullptr;
}

}  // namespace vilrt::onnx::detail
