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
  std::vector<KernelKindInfo> t = {
#define VILRT_KERNEL_KIND(Id, code, since, op, packed_ok, fp32_island, fp32_inputs) \
  {K::Id, #Id, O::op == O::kCount ? std::nullopt : std::optional<O>(O::op), packed_ok, fp32_island, fp32_inputs},
#include "vilrt/ir/ops.def"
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
