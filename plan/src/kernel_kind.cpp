// The kernel-kind table: one row per KernelKind, checked for completeness at first use.
#include "vilrt/plan/kernel_kind.h"

#include <algorithm>
#include <vector>

#include "vilrt/error.h"

namespace vilrt::plan {
namespace {

using K = KernelKind;
using O = ir::OpType;

std::vector<KernelKindInfo> make_table() {
  // kind, name, reference op, packed_ok, fp32_island, fp32_inputs
  std::vector<KernelKindInfo> t = {
      {K::Conv2d, "Conv2d", O::FusedConv, true, false, false},
      {K::ConvDepthwise, "ConvDepthwise", O::FusedConv, true, false, false},
      {K::ConvPointwise, "ConvPointwise", O::FusedConv, true, false, false},
      {K::Conv1d, "Conv1d", O::FusedConv, false, false, false},
      {K::Gemm, "Gemm", O::Gemm, false, false, false},
      {K::MatMul, "MatMul", O::MatMul, false, false, false},
      {K::Relu, "Relu", O::Relu, true, false, false},
      {K::HardSwish, "HardSwish", O::HardSwish, true, false, false},
      {K::HardSigmoid, "HardSigmoid", O::HardSigmoid, true, false, false},
      {K::Sigmoid, "Sigmoid", O::Sigmoid, true, false, false},
      {K::Gelu, "Gelu", O::Gelu, true, false, false},
      {K::Erf, "Erf", O::Erf, true, false, false},
      {K::Sqrt, "Sqrt", O::Sqrt, true, false, false},
      {K::Add, "Add", O::Add, true, false, false},
      {K::Sub, "Sub", O::Sub, true, false, false},
      {K::Mul, "Mul", O::Mul, true, false, false},
      {K::Div, "Div", O::Div, true, false, false},
      {K::Pow, "Pow", O::Pow, true, false, false},
      {K::GlobalAveragePool, "GlobalAveragePool", O::GlobalAveragePool, true, false, false},
      {K::ReduceMean, "ReduceMean", O::ReduceMean, false, true, false},
      {K::Softmax, "Softmax", O::Softmax, false, true, true},
      {K::LayerNorm, "LayerNorm", O::LayerNorm, false, true, true},
      {K::BatchNorm, "BatchNorm", O::BatchNorm, true, false, false},
      {K::Concat, "Concat", O::Concat, true, false, false},
      {K::Slice, "Slice", O::Slice, false, false, false},
      {K::Transpose, "Transpose", O::Transpose, false, false, false},
      {K::Resize, "Resize", O::Resize, true, false, false},
      {K::Copy, "Copy", std::nullopt, false, false, false},
      {K::Reorder, "Reorder", std::nullopt, true, false, false},
      {K::SqueezeExcite, "SqueezeExcite", O::SqueezeExcite, true, false, false},
      {K::Eca, "Eca", O::Eca, true, false, false},
      {K::CoordAttention, "CoordAttention", O::CoordAttention, true, false, false},
      {K::GlobalQueryAttention, "GlobalQueryAttention", O::GlobalQueryAttention, true, true, false},
      {K::GateBlend, "GateBlend", O::GateBlend, true, false, false},
  };
  std::sort(t.begin(), t.end(), [](const KernelKindInfo& a, const KernelKindInfo& b) { return a.kind < b.kind; });
  for (size_t i = 0; i < t.size(); ++i)
    if (size_t(t[i].kind) != i) throw Error(ErrorCategory::Internal, fmt::format("kernel-kind table has no row for kind #{}", i));
  if (t.size() != size_t(KernelKind::kCount)) throw Error(ErrorCategory::Internal, "kernel-kind table size differs from kCount");
  return t;
}

const std::vector<KernelKindInfo>& table() {
  static const std::vector<KernelKindInfo> t = make_table();
  return t;
}

}  // namespace

const KernelKindInfo& kernel_kind_info(KernelKind k) {
  if (size_t(k) >= table().size()) fail(ErrorCategory::Internal, "kernel kind #{} is out of range", unsigned(k));
  return table()[size_t(k)];
}

const char* kernel_kind_name(KernelKind k) { return kernel_kind_info(k).name; }

std::optional<KernelKind> kernel_kind_from_name(std::string_view name) {
  for (const auto& r : table())
    if (name == r.name) return r.kind;
  return std::nullopt;
}

bool is_conv_kind(KernelKind k) {
  return k == K::Conv2d || k == K::ConvDepthwise || k == K::ConvPointwise || k == K::Conv1d;
}

}  // namespace vilrt::plan
