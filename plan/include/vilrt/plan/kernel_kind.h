// vilrt/plan/kernel_kind.h — the plan's kernel kinds and their one explicit table.
//
// A plan kernel's kind tells a backend which shader / routine runs it. Values are stored in plan
// files: append only (a new kind bumps the plan format version). Each row gives the IR op whose
// reference kernel defines the semantics (the plain plan executor runs that), whether the kind
// accepts the channel-packed NC4HW4 layout on its rank-4 activations, and whether it is an FP32
// island under --fp16 (numerically sensitive: softmax logits, normalisation statistics, attention
// sums) and whether its inputs must be stored FP32 as well (softmax logits, LayerNorm input). Operand order = the IR op's input order (ir/src/op_table.cpp).
// Thread-safety: immutable static data.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "vilrt/ir/ops.h"

namespace vilrt::plan {

enum class KernelKind : uint16_t {
  Conv2d = 0,          // FusedConv semantics: conv + bias + activation + blend + residual
  ConvDepthwise = 1,   // groups == Cin == Cout
  ConvPointwise = 2,   // 1x1, stride 1, no padding, groups 1
  Conv1d = 3,
  Gemm = 4,
  MatMul = 5,
  Relu = 6, HardSwish = 7, HardSigmoid = 8, Sigmoid = 9, Gelu = 10, Erf = 11, Sqrt = 12,
  Add = 13, Sub = 14, Mul = 15, Div = 16, Pow = 17,
  GlobalAveragePool = 18,
  ReduceMean = 19,
  Softmax = 20,
  LayerNorm = 21,
  BatchNorm = 22,
  Concat = 23,         // only where concat elimination could not turn it into views
  Slice = 24,
  Transpose = 25,
  Resize = 26,
  Copy = 27,           // reshape that is not a view: dense logical copy into a new shape
  Reorder = 28,        // layout / dtype conversion between bindings of the same logical shape
  SqueezeExcite = 29,
  Eca = 30,
  CoordAttention = 31,
  GlobalQueryAttention = 32,
  GateBlend = 33,
  kCount  // keep last
};

struct KernelKindInfo {
  KernelKind kind;
  const char* name;
  std::optional<ir::OpType> op;  // reference semantics; nullopt for Copy / Reorder
  bool packed_ok;                // rank-4 activations may be NC4HW4
  bool fp32_island;              // under --fp16: output stored FP32, weights FP32
  bool fp32_inputs;              // under --fp16: its activation inputs are stored FP32 too
};

const KernelKindInfo& kernel_kind_info(KernelKind k);  // throws Internal on an invalid kind
const char* kernel_kind_name(KernelKind k);
std::optional<KernelKind> kernel_kind_from_name(std::string_view name);
bool is_conv_kind(KernelKind k);

}  // namespace vilrt::plan
