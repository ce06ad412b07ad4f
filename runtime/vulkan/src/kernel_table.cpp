// The Vulkan dispatch table: plan kernel kind -> family encoder. A kind missing here runs on the CPU.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {
using K = plan::KernelKind;
// Every kind but the element-wise ones: a kind whose op has an element-wise code in the op table
// (ir/include/vilrt/ir/ops.def) runs encode_eltwise.
constexpr KernelRow kRows[] = {
    {K::Conv2d, encode_conv, false},          {K::ConvDepthwise, encode_conv, false},
    {K::ConvPointwise, encode_conv, false},   {K::Conv1d, encode_conv, false},
    {K::Gemm, encode_matmul, true},           {K::MatMul, encode_matmul, true},
    {K::BatchNorm, encode_batchnorm, false},
    {K::GlobalAveragePool, encode_reduce, true}, {K::ReduceMean, encode_reduce, true},
    {K::Softmax, encode_softmax, true},       {K::LayerNorm, encode_layernorm, true},
    {K::Concat, encode_concat, false},        {K::Slice, encode_slice, false},
    {K::Transpose, encode_transpose, false},  {K::Copy, encode_copy, false},
    {K::Reorder, encode_copy, false},         {K::Resize, encode_resize, false},
    {K::SqueezeExcite, encode_se, true},      {K::Eca, encode_eca, true},
    {K::CoordAttention, encode_coordatt, true}, {K::GlobalQueryAttention, encode_gqa, true},
};

const std::vector<KernelRow>& rows() {
  static const std::vector<KernelRow> r = [] {
    std::vector<KernelRow> v(std::begin(kRows), std::end(kRows));
    for (size_t k = 0; k < size_t(K::kCount); ++k) {
      const auto& op = plan::kernel_kind_info(K(k)).op;
      if (op && ir::is_eltwise_op(*op)) v.push_back({K(k), encode_eltwise, false});
    }
    return v;
  }();
  return r;
}
}  // namespace

const KernelRow* kernel_row(plan::KernelKind kind) {
  for (const auto& r : rows())
    if (r.kind == kind) return &r;
  return nullptr;
}

std::vector<Dispatch> encode_kernel(const KernelArgs& a, EncodeEnv& env) {
  const KernelRow* r = kernel_row(a.k.kind);
  if (!r) unsupported(a.k, "no Vulkan shader for this kind");
  std::vector<Dispatch> out;
  if (r->fp32_math_only && a.precision == shaders::Precision::F16Arith) {  // no f16a build: f16 storage, f32 math
    KernelArgs b{a.k, shaders::Precision::F16Storage, a.in, a.out};
    r->encode(b, env, out);
  } else {
    r->encode(a, env, out);
  }
  tile_grid(out, env.caps.max_workgroup_count);  // grids beyond maxComputeWorkGroupCount: several dispatches
  return out;
}

Dispatch new_dispatch(const std::string& family, shaders::Precision p, const std::string& label) {
  Dispatch d;
  d.key.family = family;
  d.key.precision = p;
  d.label = label;
  return d;
}

void check_loop(const plan::Kernel& k, int64_t iterations, const std::string& what) {
  if (iterations > kMaxInvocationLoop)
    unsupported(k, fmt::format("{}: {} loop iterations per invocation (at most {})", what, iterations, kMaxInvocationLoop));
}

void unsupported(const plan::Kernel& k, const std::string& why) {
  throw Error(ErrorCategory::Unsupported, fmt::format("{}: {}", kernel_label(k), why));
}

std::string kernel_label(const plan::Kernel& k) { return fmt::format("{} '{}'", plan::kernel_kind_name(k.kind), k.name); }

}  // namespace vilrt::vk
