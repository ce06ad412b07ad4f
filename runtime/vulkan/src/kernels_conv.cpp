// Conv family host side: picks conv1x1 (tiled GEMM), dwconv or the general conv shader.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {

// Rank-3 tensors of 1-D convs, [N, C, L], are padded to (1, N, C, L); view them as (N, C, 1, L).
DTensor as_nchw(DTensor t) {
  if (t.rank != 3) return t;
  t.dims = {t.dims[1], t.dims[2], 1, t.dims[3]};
  t.st = {t.st[1], t.st[2], 0, t.st[3]};
  return t;
}

bool flat_hw(const DTensor& t) { return t.dims[2] == 1 || t.st[2] == t.st[3] * t.dims[3]; }

}  // namespace

void encode_conv(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  if (!k.has_conv) unsupported(k, "conv kernel without conv parameters");
  if (!a.in.at(0) || !a.in.at(1)) unsupported(k, "conv without input or weight");
  const DTensor x = as_nchw(*a.in[0]);
  const DTensor y = as_nchw(a.out);
  const DTensor& w = *a.in[1];
  const plan::ConvParams& cp = k.conv;
  const int64_t N = x.dims[0], C = x.dims[1], H = x.dims[2], W = x.dims[3];
  const int64_t OC = y.dims[1], OH = y.dims[2], OW = y.dims[3];
  const int64_t G = cp.groups, CG = C / G, OCG = OC / G;
  const bool one_d = a.in[0]->rank == 3;
  const int KH = one_d ? 1 : cp.kernel_h, KW = cp.kernel_w;
  const int SH = one_d ? 1 : cp.stride_h, SW = cp.stride_w;
  const int DH = one_d ? 1 : cp.dilation_h, DW = cp.dilation_w;
  const int PT = one_d ? 0 : cp.pad_top, PL = cp.pad_left;
  if (w.numel() != OC * CG * KH * KW) unsupported(k, fmt::format("weight has {} elements, expected {}", w.numel(), OC * CG * KH * KW));
  const bool pointwise = KH == 1 && KW == 1 && SH == 1 && SW == 1 && PT == 0 && PL == 0 && G == 1 && OH == H && OW == W &&
                         flat_hw(x) && flat_hw(y) && !one_d;
  const bool depthwise = G == C && G == OC && G > 1;
  const char* family = pointwise ? "conv1x1" : depthwise ? "dwconv" : "conv";
  Dispatch d = new_dispatch(family, a.precision, k.name);
  const auto al = env.align();
  d.bind(0, y, al, true);
  d.bind(1, x, al);
  d.bind(2, w, al);
  const auto& ep = k.epilogue;
  auto opt = [&](size_t i) -> const DTensor* { return i < a.in.size() && a.in[i] ? &*a.in[i] : nullptr; };
  if (const DTensor* b = opt(2)) d.bind(3, *b, al);
  const DTensor* r = opt(3);
  const DTensor* ga = opt(4);
  const DTensor* gb = opt(5);
  if (r) d.bind(4, as_nchw(*r).broadcast_to(y.dims), al);
  if (ga && gb) {
    d.bind(5, as_nchw(*ga).broadcast_to(y.dims), al);
    d.bind(6, as_nchw(*gb).broadcast_to(y.dims), al);
  }
  d.set_spec(1, int32_t(ep.activation));
  d.set_spec(2, KH);
  d.set_spec(3, KW);
  d.set_spec(4, SH);
  d.set_spec(5, SW);
  d.set_spec(7, opt(2) ? 1 : 0);
  d.set_spec(8, r ? 1 : 0);
  d.set_spec(9, ga && gb ? 1 : 0);
  auto& P = d.params;
  const int32_t ext[4][4] = {{int32_t(N), int32_t(C), int32_t(H), int32_t(W)},
                             {int32_t(OC), int32_t(OH), int32_t(OW), int32_t(G)},
                             {PT, PL, DH, DW},
                             {SH, SW, int32_t(CG), int32_t(OCG)}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) P.i[kFirstExtra + i][j] = ext[i][j];
  P.f[0][0] = ep.alpha;
  P.f[0][1] = ep.beta;
  const bool cpu = env.caps.is_cpu();
  if (pointwise && cpu) {  // register-only path: no barriers, uniform weights (see conv1x1.comp)
    const int doc = OC >= 16 ? 16 : OC >= 8 ? 8 : 4;
    d.set_spec(13, 0);
    d.set_spec(14, doc);
    d.set_spec(15, 1);
    d.set_local(16, 1, 1);
    d.groups = {div_up(H * W, 16), div_up(OC, doc), uint32_t(N)};
  } else if (pointwise) {
    d.set_local(8, 8, 1);
    d.groups = {div_up(H * W, 32), div_up(OC, 32), uint32_t(N)};
  } else if (depthwise) {
    d.set_local(16, 1, 1);
    d.groups = {div_up(div_up(OW, 4), 16), uint32_t(OH), uint32_t(N * C)};
  } else {
    const int oct = G != 1 ? 1 : cpu ? (OC >= 16 ? 16 : OC >= 8 ? 8 : 4) : 4;
    const int owt = cpu && G == 1 ? 1 : 4;
    d.set_spec(13, oct);
    d.set_spec(14, owt);
    d.set_local(16, 1, 1);
    d.groups = {div_up(div_up(OW, owt), 16), uint32_t(OH), uint32_t(N * div_up(OC, oct))};
  }
  out.push_back(std::move(d));
}

}  // namespace vilrt::vk
