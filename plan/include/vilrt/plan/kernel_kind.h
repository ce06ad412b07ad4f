// vilrt/plan/kernel_kind.h — the plan's kernel kinds and their one explicit table.
//
// A plan kernel's kind tells a backend which shader / routine runs it. The kinds are the
// VILRT_KERNEL_KIND rows of the op table (ir/include/vilrt/ir/ops.def), with explicit values stored in
// plan files: append only (a new kind bumps the plan format version). Each row gives the IR op whose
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
#define VILRT_KERNEL_KIND(Id, code, ...) Id = code,
#include "vilrt/ir/ops.def"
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
