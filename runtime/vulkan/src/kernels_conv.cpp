// Conv family host side: picks conv1x1 (tiled GEMM), dwconv or the general conv shader.
#include <algorithm>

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

// ---- texel families (conv4, dw4) ----
enum class TexelForm { None, Conv, Flat, Depthwise };

uint64_t texels_of(const DTensor& t) { return (t.extent + 4 * t.elem_size() - 1) / (4 * t.elem_size()); }

// Which texel family runs kernel a, if any: groups 1 or depthwise, 2-D, X and Y NC4HW4 on texel
// boundaries, Y's padding lanes its own unless OC is a multiple of 4, sizes within the device's
// texel-buffer limit, and the device reads RGBA texels of the storage type.
TexelForm texel_form(const KernelArgs& a, const Capabilities& caps) {
  const plan::Kernel& k = a.k;
  if (!k.has_conv || a.in.empty() || !a.in[0]) return TexelForm::None;
  const DTensor& x = *a.in[0];
  const DTensor& y = a.out;
  if (!texel_readable(x, caps) || !texel_output(y, a.precision, caps)) return TexelForm::None;
  const int64_t C = x.dims[1], OC = y.dims[1], G = k.conv.groups;
  const bool dw = G == C && G == OC && G > 1;
  if (G != 1 && !dw) return TexelForm::None;
  const auto& cp = k.conv;
  const uint64_t wtexels = uint64_t((OC + 3) / 4) * (dw ? 1 : (C + 3) / 4) * cp.kernel_h * cp.kernel_w * (dw ? 1 : 4);
  if (texels_of(x) >= caps.max_texel_elements || wtexels >= caps.max_texel_elements) return TexelForm::None;
  if (dw) return TexelForm::Depthwise;
  const bool flat = cp.kernel_h == 1 && cp.kernel_w == 1 && cp.stride_h == 1 && cp.stride_w == 1 && cp.pad_top == 0 && cp.pad_left == 0 &&
                    y.dims[2] == x.dims[2] && y.dims[3] == x.dims[3] && flat_hw(x);
  return flat ? TexelForm::Flat : TexelForm::Conv;
}

void encode_conv_texel(const KernelArgs& a, TexelForm form, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = *a.in[0];
  const DTensor& y = a.out;
  const DTensor& w = *a.in.at(1);
  const plan::ConvParams& cp = k.conv;
  const int64_t N = x.dims[0], C = x.dims[1], H = x.dims[2], W = x.dims[3];
  const int64_t OC = y.dims[1], OH = y.dims[2], OW = y.dims[3];
  const int64_t G = cp.groups, CG = C / G, OCG = OC / G;
  const bool dw = form == TexelForm::Depthwise;
  const WeightPack pack = dw ? WeightPack::DwTexel : WeightPack::ConvTexel;
  const int64_t want = packed_weight_elements(pack, {OC, CG, cp.kernel_h, cp.kernel_w});
  if (w.numel() != want) unsupported(k, fmt::format("texel-packed weight has {} elements, expected {}", w.numel(), want));
  // FP32 accumulation in every variant: an f16a request runs the f16 storage build.
  const shaders::Precision prec = a.precision == shaders::Precision::F16Arith ? shaders::Precision::F16Storage : a.precision;
  Dispatch d = new_dispatch(dw ? "dw4" : "conv4", prec, k.name);
  const VkDeviceSize al = env.align();
  d.bind(0, y, al, true);
  d.bind_texel(1, x);
  d.bind_texel(2, w);
  auto opt = [&](size_t i) -> const DTensor* { return i < a.in.size() && a.in[i] ? &*a.in[i] : nullptr; };
  if (const DTensor* b = opt(2)) d.bind(3, *b, al);
  auto epi = [&](uint32_t slot, const DTensor& t) {
    const DTensor bt = t.broadcast_to(y.dims);
    const int mode = texel_operand(t, y) ? 2 : 1;  // texels, or element loads (channel broadcast, other layouts)
    if (mode == 2) d.bind_texel(slot, bt); else d.bind(slot, bt, al);
    return mode;
  };
  const DTensor* r = opt(3);
  const DTensor* ga = opt(4);
  const DTensor* gb = opt(5);
  const int rmode = r ? epi(4, *r) : 0;
  int bmode = 0;
  if (ga && gb) {
    const int ma = epi(5, *ga), mb = epi(6, *gb);
    if (ma != mb) {  // one mode for both: element loads
      d.bind(5, ga->broadcast_to(y.dims), al);
      d.bind(6, gb->broadcast_to(y.dims), al);
      d.texels[5] = d.texels[6] = {};
      bmode = 1;
    } else {
      bmode = ma;
    }
  }
  // 16 columns for stride-1 depthwise (each tap row's segment serves twice the outputs: interleaved A/B
  // on lavapipe, depthwise kind total 4-9 % lower), 8 otherwise (16 spills in conv4's tile).
  const int npx = dw && cp.stride_w == 1 ? 16 : 8;
  const int noc4 = dw ? 1 : (OC + 3) / 4 >= 4 && (C + 3) / 4 >= 16 ? 4 : ((OC + 3) / 4 >= 2 ? 2 : 1);
  d.set_spec(shaders::kSpecActivation, int32_t(k.epilogue.activation));
  d.set_spec(shaders::kSpecKernelH, cp.kernel_h);
  d.set_spec(shaders::kSpecKernelW, cp.kernel_w);
  d.set_spec(shaders::kSpecStrideH, cp.stride_h);
  d.set_spec(shaders::kSpecStrideW, cp.stride_w);
  d.set_spec(shaders::kSpecHasBias, opt(2) ? 1 : 0);
  d.set_spec(shaders::kSpecHasResidual, rmode);
  d.set_spec(shaders::kSpecHasBlend, bmode);
  d.set_spec(shaders::kSpecTexelNpx, npx);
  if (!dw) {
    d.set_spec(shaders::kSpecConv4Noc4, noc4);
    d.set_spec(shaders::kSpecConv4Flat, form == TexelForm::Flat ? 1 : 0);
  }
  d.set_spec(shaders::kSpecDilationW, cp.dilation_w);
  auto& P = d.params;
  P.set_i(shaders::kPiDims, int32_t(N), int32_t(C), int32_t(H), int32_t(W));
  P.set_i(shaders::kPiConvOut, int32_t(OC), int32_t(OH), int32_t(OW), int32_t(G));
  P.set_i(shaders::kPiConvPadDil, cp.pad_top, cp.pad_left, cp.dilation_h, cp.dilation_w);
  P.set_i(shaders::kPiConvStride, cp.stride_h, cp.stride_w, int32_t(CG), int32_t(OCG));
  P.set_f(shaders::kPfAct, k.epilogue.alpha, k.epilogue.beta);
  const uint32_t lsx = env.caps.is_cpu() ? 8 : 64;  // one SIMD chunk per workgroup on llvmpipe
  d.set_local(lsx, 1, 1);
  const int64_t tiles = form == TexelForm::Flat ? (OH * OW + npx - 1) / npx : OH * ((OW + npx - 1) / npx);
  const int64_t qz = dw ? (C + 3) / 4 : ((OC + 3) / 4 + noc4 - 1) / noc4;
  d.groups = {div_up(tiles, lsx), 1, uint32_t(N * qz)};
  out.push_back(std::move(d));
}

}  // namespace

WeightPack weight_pack(const KernelArgs& a, size_t i, const Capabilities& caps) {
  if (i != 1 || !plan::is_conv_kind(a.k.kind)) return WeightPack::Dense;
  switch (texel_form(a, caps)) {
    case TexelForm::None: return WeightPack::Dense;
    case TexelForm::Depthwise: return WeightPack::DwTexel;
    default: return WeightPack::ConvTexel;
  }
}

void encode_conv(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  if (!k.has_conv) unsupported(k, "conv kernel without conv parameters");
  if (!a.in.at(0) || !a.in.at(1)) unsupported(k, "conv without input or weight");
  {  // every conv shader loops over (a quad of) the group's input channels and the taps at most
    const plan::ConvParams& c = k.conv;
    const int64_t cg = as_nchw(*a.in[0]).dims[1] / std::max<int64_t>(c.groups, 1);
    check_loop(k, cg * c.kernel_h * c.kernel_w, "conv reduction");
  }
  if (const TexelForm tf = texel_form(a, env.caps); tf != TexelForm::None) {
    encode_conv_texel(a, tf, env, out);
    return;
  }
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
  d.set_spec(shaders::kSpecActivation, int32_t(ep.activation));
  d.set_spec(shaders::kSpecKernelH, KH);
  d.set_spec(shaders::kSpecKernelW, KW);
  d.set_spec(shaders::kSpecStrideH, SH);
  d.set_spec(shaders::kSpecStrideW, SW);
  d.set_spec(shaders::kSpecHasBias, opt(2) ? 1 : 0);
  d.set_spec(shaders::kSpecHasResidual, r ? 1 : 0);
  d.set_spec(shaders::kSpecHasBlend, ga && gb ? 1 : 0);
  auto& P = d.params;
  P.set_i(shaders::kPiDims, int32_t(N), int32_t(C), int32_t(H), int32_t(W));
  P.set_i(shaders::kPiConvOut, int32_t(OC), int32_t(OH), int32_t(OW), int32_t(G));
  P.set_i(shaders::kPiConvPadDil, PT, PL, DH, DW);
  P.set_i(shaders::kPiConvStride, SH, SW, int32_t(CG), int32_t(OCG));
  P.set_f(shaders::kPfAct, ep.alpha, ep.beta);
  const bool cpu = env.caps.is_cpu();
  if (pointwise && cpu) {  // register-only path: no barriers, uniform weights (see conv1x1.comp)
    const int doc = OC >= 16 ? 16 : OC >= 8 ? 8 : 4;
    d.set_spec(shaders::kSpecConv1x1UseShared, 0);
    d.set_spec(shaders::kSpecConv1x1Doc, doc);
    d.set_spec(shaders::kSpecConv1x1Dpx, 1);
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
    d.set_spec(shaders::kSpecConvOct, oct);
    d.set_spec(shaders::kSpecConvOwt, owt);
    d.set_local(16, 1, 1);
    d.groups = {div_up(div_up(OW, owt), 16), uint32_t(OH), uint32_t(N * div_up(OC, oct))};
  }
  out.push_back(std::move(d));
}

}  // namespace vilrt::vk
