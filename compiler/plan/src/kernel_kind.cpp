// The kernel-kind table: one row per KernelKind, checked for completeness at first use.
#include "vilrt/compiler/kernel_kind.h"

#include <algorithm>
#include <vector>

#include "vilrt/error.h"

namespace vilrt::plan {
namespace {

using K = KernelKind;
using O = ir::OpType;

std::vector<KernelKindInfo> make_table() {
  // kind, name, reference op, packed_ok, fp32_island
  std::vector<KernelKindInfo> t = {
      {K::Conv2d, "Conv2d", O::FusedConv, true, false},
      {K::ConvDepthwise, "ConvDepthwise", O::FusedConv, true, false},
      {K::ConvPointwise, "ConvPointwise", O::FusedConv, true, false},
      {K::Conv1d, "Conv1d", O::FusedConv, false, false},
      {K::Gemm, "Gemm", O::Gemm, false, false},
      {K::MatMul, "MatMul", O::MatMul, false, false},
      {K::Relu, "Relu", O::Relu, true, false},
      {K::HardSwish, "HardSwish", O::HardSwish, true, false},
      {K::HardSigmoid, "HardSigmoid", O::HardSigmoid, true, false},
      {K::Sigmoid, "Sigmoid", O::Sigmoid, true, false},
      {K::Gelu, "Gelu", O::Gelu, true, false},
      {K::Erf, "Erf", O::Erf, true, false},
      {K::Sqrt, "Sqrt", O::Sqrt, true, false},
      {K::Add, "Add", O::Add, true, false},
      {K::Sub, "Sub", O::Sub, true, false},
      {K::Mul, "Mul", O::Mul, true, false},
      {K::Div, "Div", O::Div, true, false},
      {K::Pow, "Pow", O::Pow, true, false},
      {K::GlobalAveragePool, "GlobalAveragePool", O::GlobalAveragePool, true, false},
      {K::ReduceMean, "ReduceMean", O::ReduceMean, false, true},
      {K::Softmax, "Softmax", O::Softmax, false, true},
      {K::LayerNorm, "LayerNorm", O::LayerNorm, false, true},
      {K::BatchNorm, "BatchNorm", O::BatchNorm, true, false},
      {K::Concat, "Concat", O::Concat, true, false},
      {K::Slice, "Slice", O::Slice, false, false},
      {K::Transpose, "Transpose", O::Transpose, false, false},
      {K::Resize, "Resize", O::Resize, true, false},
      {K::Copy, "Copy", std::nullopt, false, false},
      {K::Reorder, "Reorder", std::nullopt, true, false},
      {K::SqueezeExcite, "SqueezeExcite", O::SqueezeExcite, true, false},
      {K::Eca, "Eca", O::Eca, true, false},
      {K::CoordAttention, "CoordAttention", O::CoordAttention, true, false},
      {K::GlobalQueryAttention, "GlobalQueryAttention", O::GlobalQueryAttention, true, true},
      {K::GateBlend, "GateBlend", O::GateBlend, true, false},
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
