// The CPU backend's dispatch table: plan kernel kind -> Op factory; make_op and has_fast_path.
#include "conv.h"
#include "factories.h"

namespace vilrt::cpu {
namespace {

using Maker = std::unique_ptr<Op> (*)(const Plan&, const Kernel&, const KernelTable&);

// The dispatch table, by plan kernel kind (checked complete by tests/cpu).
struct Row {
  KernelKind kind;
  Maker make;
};
// Every kind but the element-wise ones (whose op has an element-wise code in the op table: they all
// run make_elementwise). tests/cpu checks that every kind has a maker.
constexpr Row kTable[] = {
    {KernelKind::Conv2d, make_conv},          {KernelKind::ConvDepthwise, make_conv},     {KernelKind::ConvPointwise, make_conv},
    {KernelKind::Conv1d, make_conv},          {KernelKind::Gemm, make_gemm},              {KernelKind::MatMul, make_matmul},
    {KernelKind::GlobalAveragePool, make_pool}, {KernelKind::ReduceMean, make_reduce_mean}, {KernelKind::Softmax, make_rows},
    {KernelKind::LayerNorm, make_rows},       {KernelKind::BatchNorm, make_batchnorm},    {KernelKind::Concat, make_concat},
    {KernelKind::Slice, make_copy},           {KernelKind::Transpose, make_copy},         {KernelKind::Resize, make_resize},
    {KernelKind::Copy, make_copy},            {KernelKind::Reorder, make_copy},           {KernelKind::SqueezeExcite, make_fused_attention},
    {KernelKind::Eca, make_fused_attention},  {KernelKind::CoordAttention, make_fused_attention},
    {KernelKind::GlobalQueryAttention, make_fused_attention},
};

Maker maker_for(KernelKind k) {
  for (const auto& r : kTable)
    if (r.kind == k) return r.make;
  const auto& op = plan::kernel_kind_info(k).op;
  if (op && ir::is_eltwise_op(*op)) return make_elementwise;
  return nullptr;
}

}  // namespace

std::unique_ptr<Op> make_op(const Plan& p, uint32_t k, const KernelTable& t, int, bool bf16, bool winograd) {
  const Kernel& kn = p.kernels[k];
  Maker m = maker_for(kn.kind);
  if (m) {
    try {
      if ((bf16 || winograd) && plan::is_conv_kind(kn.kind)) {
        auto op = make_conv(p, kn, t);
        auto& conv = *static_cast<ConvOp*>(op.get());
        // Which convs may take BF16: a bf16 plan says so per kernel (plan::Kernel::bf16: the
        // compiler's rule or its calibration); the engine option on an fp16 plan applies the
        // compiler's default rule (plan::kBf16MinCoutPerGroup, no FP32 island).
        const bool allowed = p.bf16 ? kn.bf16 : kn.fp32_reason.empty() && conv.d.cout / conv.d.groups >= plan::kBf16MinCoutPerGroup;
        // Winograd first: where it applies it beats the BF16 GEMM or matches it, and keeps FP32
        // arithmetic (LiteViLNet 384x1248, 2 threads: msfm.4's 3x3 convs 2.7 ms against 3.1; a
        // calibrated bf16 plan's 16-output 3x3s at 96x312 and 192x624, three alternating profiles:
        // 9.1-11.2 ms on the BF16 row path, 9.1-10.8 on Winograd); FP32 islands never take BF16.
        const bool wino = winograd && to_winograd(conv, t);
        if (!wino && bf16 && allowed) to_bf16(conv, t);
        return op;
      }
      return m(p, kn, t);
    } catch (const NoFast& e) {
      return make_generic(p, k, e.why);
    }
  }
  return make_generic(p, k, "no CPU kernel for this kind");
}

bool has_fast_path(const Plan& p, uint32_t k, std::string* why) {
  const Kernel& kn = p.kernels[k];
  Maker m = maker_for(kn.kind);
  if (!m) {
    if (why) *why = "no CPU kernel for this kind";
    return false;
  }
  try {
    m(p, kn, kernel_table_scalar());
    return true;
  } catch (const NoFast& e) {
    if (why) *why = e.why;
    return false;
  }
}

}  // namespace vilrt::cpu
