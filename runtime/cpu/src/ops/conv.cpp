// Conv kernels (Conv2d / ConvDepthwise / ConvPointwise / Conv1d): descriptor, weight repacking.
#include "conv.h"

#include <cstring>

namespace vilrt::cpu {


std::unique_ptr<Op> make_conv(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<ConvOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  op->res = operand_planes(p, kn, 3);
  if (has_operand(kn, 4) != has_operand(kn, 5)) no_fast("blend needs both A and B");
  op->ga = operand_planes(p, kn, 4);
  op->gb = operand_planes(p, kn, 5);
  const std::vector<float> w = weight_of(p, kn, 1);
  const bool one_d = p.bindings[kn.operands[0].index].shape.size() == 3;
  const auto& xs = p.bindings[kn.operands[0].index].shape;
  const auto& ys = p.bindings[kn.outputs[0]].shape;
  if (xs.size() != 4 && !one_d) no_fast("conv input rank");
  // The typed conv fields and epilogue, which plan::verify checked against the attributes.
  const plan::ConvParams& c = kn.conv;
  ConvDesc& d = op->d;
  d.n = xs[0];
  d.cin = xs[1];
  d.h = one_d ? 1 : xs[2];
  d.w = xs.back();
  d.cout = ys[1];
  d.oh = one_d ? 1 : ys[2];
  d.ow = ys.back();
  if (!kn.has_conv) no_fast("conv kernel without conv parameters");
  d.kh = c.kernel_h;
  d.kw = c.kernel_w;
  d.sh = c.stride_h;
  d.sw = c.stride_w;
  d.dh = c.dilation_h;
  d.dw = c.dilation_w;
  d.pt = c.pad_top;
  d.pl = c.pad_left;
  d.groups = c.groups;
  d.act = {kn.epilogue.activation, kn.epilogue.alpha, kn.epilogue.beta};
  d.has_res = op->res.valid;
  d.has_blend = op->ga.valid;
  std::vector<float> b(size_t(d.cout), 0.f);
  if (has_operand(kn, 2)) b = weight_of(p, kn, 2);
  if (op->x.n != op->y.n) no_fast("batch mismatch");
  const int64_t cin_g = d.cin / d.groups, cout_g = d.cout / d.groups, K = cin_g * d.kh * d.kw;
  if (d.groups == d.cin && d.groups == d.cout && cin_g == 1 && !one_d) {
    op->depthwise = true;
    op->a = w;
    op->bias = b;
    return op;
  }
  const int MR = t.conv_mr;
  const int64_t cb = (cout_g + MR - 1) / MR;
  op->a.assign(size_t(d.groups * cb * K * MR), 0.f);
  op->bias.assign(size_t(d.groups * cb * MR), 0.f);
  for (int64_t g = 0; g < d.groups; ++g)
    for (int64_t co = 0; co < cout_g; ++co) {
      const int64_t c = co / MR, r = co % MR;
      op->bias[size_t((g * cb + c) * MR + r)] = b[size_t(g * cout_g + co)];
      const float* src = w.data() + (g * cout_g + co) * K;
      float* dst = op->a.data() + (g * cb + c) * K * MR + r;
      for (int64_t k = 0; k < K; ++k) dst[k * MR] = src[k];
    }
  op->pk = PackedConv{op->a.data(), op->bias.data(), MR, K, cb};
  op->scratch = conv_scratch_floats(t, d);
  return op;
}

std::vector<float> gemm_weights(const ConvOp& op) {
  const int64_t G = op.d.groups, cout_g = op.d.cout / G, K = op.pk.k, MR = op.pk.mr, cb = op.pk.cblocks, K2 = (K + 1) / 2;
  std::vector<float> w(size_t(op.d.cout * K));
  for (int64_t co = 0; co < op.d.cout; ++co) {
    const int64_t gc = (co / cout_g) * cb + (co % cout_g) / MR, r = (co % cout_g) % MR;  // group's block, row
    for (int64_t k = 0; k < K; ++k) {
      if (op.bf16) {
        const uint32_t bits = uint32_t(op.bf16w[size_t(((gc * K2 + k / 2) * MR + r) * 2 + k % 2)]) << 16;
        std::memcpy(&w[size_t(co * K + k)], &bits, 4);
      } else {
        w[size_t(co * K + k)] = op.a[size_t((gc * K + k) * MR + r)];
      }
    }
  }
  return w;
}

bool to_winograd(ConvOp& op, const KernelTable& t) {
  const ConvDesc& d = op.d;
  if (op.depthwise || op.bf16 || !winograd_eligible(d)) return false;
  const int MR = op.pk.mr;
  const int64_t cb = op.pk.cblocks;
  const std::vector<float> w = gemm_weights(op);  // [cout][cin][3][3]
  op.a = pack_winograd(w.data(), d.cout, d.cin, MR);
  op.pk = PackedConv{op.a.data(), op.bias.data(), MR, d.cin, cb};
  op.winograd = true;
  op.scratch = winograd_scratch_floats(t, d);
  return true;
}

void to_bf16(ConvOp& op, const KernelTable& t) {
  const ConvDesc& d = op.d;
  const int64_t cout_g = d.cout / d.groups, K = op.pk.k;
  // Where it pays: the im2col path from 32 output channels per group, the row path from 16
  // (LiteViLNet's 16-channel 3x3s at 192x624: bf16 plan 384x1248 51.0 -> 45.5 ms, 2 threads, with
  // all of them on BF16). Which convs may take BF16 at all is the plan's (make_op).
  const bool rows = conv_rowmode(d, t.conv_nt);
  if (op.depthwise || t.isa != rt::CpuIsa::Avx512 || cout_g < (rows ? 16 : 32) || K < 64) return;
  const int MR = t.conv_mr;
  const int64_t cb = op.pk.cblocks, K2 = (K + 1) / 2;
  if (rows) {  // pairs over input channels: [g][cblock][cin pair][kh][kw][MR][2]
    const int64_t cin_g = d.cin / d.groups, cp_n = (cin_g + 1) / 2, taps = int64_t(d.kh) * d.kw;
    op.bf16w.assign(size_t(d.groups * cb * cp_n * taps * MR * 2), 0);
    for (int64_t gc = 0; gc < d.groups * cb; ++gc)
      for (int64_t c = 0; c < cin_g; ++c)
        for (int64_t tp = 0; tp < taps; ++tp)
          for (int r = 0; r < MR; ++r)
            op.bf16w[size_t((((gc * cp_n + c / 2) * taps + tp) * MR + r) * 2 + c % 2)] =
                float_to_bf16(op.a[size_t((gc * K + c * taps + tp) * MR + r)]);
  } else {  // pairs over K: [g][cblock][K/2][MR][2]
    op.bf16w.assign(size_t(d.groups * cb * K2 * MR * 2), 0);
    for (int64_t gc = 0; gc < d.groups * cb; ++gc)
      for (int64_t k = 0; k < K; ++k)
        for (int r = 0; r < MR; ++r)
          op.bf16w[size_t(((gc * K2 + k / 2) * MR + r) * 2 + k % 2)] = float_to_bf16(op.a[size_t((gc * K + k) * MR + r)]);
  }
  op.a.clear();
  op.a.shrink_to_fit();
  op.pk.a = reinterpret_cast<const float*>(op.bf16w.data());
  op.bf16 = conv_gemm_bf16_avx512();
  op.scratch = conv_bf16_scratch_floats(t, d);
}

}  // namespace vilrt::cpu
