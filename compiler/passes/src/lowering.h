// Lowering's state between its graph-level phases (lower.cpp: kernel kinds, layouts, views, concat
// elimination, precision) and the plan it emits (lower_emit.cpp: schedule, memory, bindings,
// kernels with packed weights, I/O): the values (tensors with layout, dtype, strides and aliasing)
// and the kernels over them. Internal to vilrt_compiler; single-threaded, plain data.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/compiler/passes.h"
#include "vilrt/plan/plan.h"

namespace vilrt::compiler::detail {

struct Value {
  std::string name;
  Shape shape;
  plan::Layout layout = plan::Layout::Plain;
  plan::DType dtype = plan::DType::F32;
  bool graph_input = false, graph_output = false;
  int alias = -1;               // value whose storage this one views
  int64_t alias_offset = 0;     // element offset into the parent's storage
  std::vector<int64_t> strides{}; // physical element strides
  bool used = false;
};

struct LIn {
  enum class T { None, Value, Weight } t = T::None;
  int value = -1;
  std::string weight;
};

struct LKernel {
  plan::KernelKind kind = plan::KernelKind::Copy;
  ir::Node node;  // op + attrs (+ name)
  std::vector<LIn> ins;
  int out = -1;
  bool packed = false;
  bool removed = false;
  bool fp32 = false, fp32_inputs = false;
  std::string fp32_reason;
  bool bf16 = false;  // bf16 plans: BF16 dot products allowed (plan::Kernel::bf16)
  double macs = 0;
  bool is_reshape = false;
};

struct Lowered {
  std::vector<Value> values;
  std::map<std::string, int> value_of;
  std::vector<LKernel> kernels;

  // The value whose storage v's alias chain ends in.
  int root(int v) const {
    while (values[size_t(v)].alias >= 0) v = values[size_t(v)].alias;
    return v;
  }
  // Elements a value's storage spans: dense, or the padded planes of pad_planes.
  static int64_t elements_of(const Value& v);
};

inline uint64_t align_up(uint64_t x, uint64_t a) { return (x + a - 1) / a * a; }

// Phases 6-11 (lower_emit.cpp): the plan from the lowered state; consumes st.kernels.
plan::Plan emit_plan(const ir::Graph& g, const PassContext& ctx, const CompileOptions& opts, CompileSummary* sum, Lowered& st);

}  // namespace vilrt::compiler::detail
