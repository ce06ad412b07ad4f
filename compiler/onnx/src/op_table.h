// The ONNX op table (internal): op type -> importer + static checker, in the style of
// onnx-tensorrt's builtin_op_importers. Adding an op = one row in op_table.cpp plus its function.
#pragma once

#include <string>
#include <vector>

#include "context.h"

namespace vilrt::onnx::detail {

using ImportFn = void (*)(NodeCtx&);
// Checks what can be checked from attributes alone (phase 1, run on every node so that all
// unsupported nodes are reported at once). Throws NodeError.
using CheckFn = void (*)(const NodeCtx&);

struct OpEntry {
  const char* op;
  int min_opset;                  // first opset (within 11..17) this entry handles
  std::vector<const char*> attrs; // every attribute the op may carry; others are reported
  CheckFn check;                  // may be null
  ImportFn import;
  const char* notes;              // limits, for docs/onnx.md and `supported_ops`
};

const std::vector<OpEntry>& op_table();
const OpEntry* find_op(const std::string& op_type);

}  // namespace vilrt::onnx::detail
