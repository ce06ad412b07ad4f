// The conv cases of the conformance table: dense (GEMM, flat 1x1, row-direct on wide rows),
// Winograd F(4x4, 3x3), depthwise, grouped, dilated, strided, 1-D (ECA's channel conv), every
// epilogue (bias, activation, residual, blend) and every activation of the op table, on odd channel
// counts (3, 5, 13, 15, 17, 33, 37, 960) so vector tails are hit.
#include <fmt/format.h>

#include "case_table.h"
#include "vilrt/ir/ops.h"

namespace vilrt::conformance {
namespace {

using ir::OpType;

struct ConvSpec {
  int64_t cin, cout, h, w, k, s, p, d, g;
  std::string act;
  bool bias = true, res = false, blend = false;
  float alpha = 0.2f, beta = 0.5f;
};

Case conv(std::string name, ConvSpec c) {
  const bool depthwise = c.g == c.cin && c.g == c.cout && c.g > 1;
  const int64_t oh = (c.h + 2 * c.p - c.d * (c.k - 1) - 1) / c.s + 1, ow = (c.w + 2 * c.p - c.d * (c.k - 1) - 1) / c.s + 1;
  const bool bf16 = !depthwise && c.cout / c.g >= 32 && c.cin / c.g * c.k * c.k >= 64;
  // Winograd from 8 channels and 16 tiles of 4x4 outputs (a vector of tiles) up
  const bool wino = c.g == 1 && c.k == 3 && c.s == 1 && c.d == 1 && c.cin >= 8 && c.cout >= 8 && ((oh + 3) / 4) * ((ow + 3) / 4) >= 16;
  Case out{std::move(name), [=] {
             Builder b;
             std::vector<std::string> ins{b.in({1, c.cin, c.h, c.w}), b.w({c.cout, c.cin / c.g, c.k, c.k}, -0.5f, 0.5f),
                                          c.bias ? b.w({c.cout}) : ""};
             if (c.res || c.blend) ins.push_back(c.res ? b.in({1, c.cout, oh, ow}) : "");
             if (c.blend) {
               ins.push_back(b.in({1, c.cout, oh, ow}));
               ins.push_back(b.in({1, c.cout, oh, ow}));
             }
             return b.done(OpType::FusedConv, ins,
                           {{"strides", std::vector<int64_t>{c.s, c.s}}, {"pads", std::vector<int64_t>{c.p, c.p, c.p, c.p}},
                            {"dilations", std::vector<int64_t>{c.d, c.d}}, {"group", c.g}, {"activation", c.act}, {"alpha", c.alpha},
                            {"beta", c.beta}});
           }};
  out.bf16 = bf16;
  out.winograd = wino;
  out.texel = c.g == 1 || depthwise;
  return out;
}

// Symmetric "same" padding for odd k.
ConvSpec same(int64_t cin, int64_t cout, int64_t h, int64_t w, int64_t k, int64_t s, int64_t g, std::string act, bool res = false,
              bool blend = false, int64_t d = 1, bool bias = true) {
  return {cin, cout, h, w, k, s, d * (k - 1) / 2, d, g, std::move(act), bias, res, blend};
}

}  // namespace

void add_conv_cases(std::vector<Case>& v) {
  // dense convs (GEMM: implicit im2col; flat 1x1 direct; row-direct on wide rows)
  v.push_back(conv("conv3x3_7to24_17x23", same(7, 24, 17, 23, 3, 1, 1, "relu")));
  v.push_back(conv("conv3x3_s2_3to16_19x29", same(3, 16, 19, 29, 3, 2, 1, "hardswish")));
  v.push_back(conv("conv3x3_wide_5to13_7x101", same(5, 13, 7, 101, 3, 1, 1, "sigmoid")));
  v.push_back(conv("conv5x5_wide_3to9_6x130", same(3, 9, 6, 130, 5, 1, 1, "gelu")));
  v.push_back(conv("conv5x5_16to13_10x13_blend", same(16, 13, 10, 13, 5, 1, 1, "gelu", false, true)));
  v.push_back(conv("conv3x3_dil2_6to7_11x13", same(6, 7, 11, 13, 3, 1, 1, "none", false, false, 2)));
  v.push_back(conv("conv3x3_dil2_13to24_9x11_res", same(13, 24, 9, 11, 3, 1, 1, "hardswish", true, false, 2)));
  v.push_back(conv("conv3x3_grouped2_12to8_9x10", same(12, 8, 9, 10, 3, 1, 2, "relu")));
  v.push_back(conv("conv3x3_grouped4_24to24_7x9_nobias", same(24, 24, 7, 9, 3, 1, 4, "none", false, false, 1, false)));
  v.push_back(conv("conv3x3_res_8to8_9x97", same(8, 8, 9, 97, 3, 1, 1, "relu", true)));
  // the row path's window with a dilated halo and per group
  v.push_back(conv("conv3x3_dil2_wide_6to7_9x101", same(6, 7, 9, 101, 3, 1, 1, "none", false, false, 2)));
  v.push_back(conv("conv3x3_grouped2_wide_12to8_7x100", same(12, 8, 7, 100, 3, 1, 2, "relu")));
  // the stride-2 row path (conv_rowmode_s2: rows of at least two pixel tiles): odd input widths (a
  // right edge inside the last vector), 5x5, a dilated halo, 1x1, per group, a residual
  v.push_back(conv("conv3x3_s2_wide_3to16_9x203", same(3, 16, 9, 203, 3, 2, 1, "hardswish")));
  v.push_back(conv("conv5x5_s2_wide_5to13_8x231_res", same(5, 13, 8, 231, 5, 2, 1, "relu", true)));
  v.push_back(conv("conv3x3_s2_dil2_wide_6to7_9x205", same(6, 7, 9, 205, 3, 2, 1, "none", false, false, 2)));
  v.push_back(conv("conv1x1_s2_wide_8to12_6x200", same(8, 12, 6, 200, 1, 2, 1, "relu")));
  v.push_back(conv("conv3x3_s2_grouped2_wide_12to8_7x201", same(12, 8, 7, 201, 3, 2, 2, "sigmoid")));
  // the BF16 row path (K >= 64, >= 32 output channels, not Winograd's): an odd channel count's zero
  // pair half, a dilated halo, a 32-pixel last tile; per group; 5x5
  v.push_back(conv("conv3x3_dil2_wide_9to33_8x130", same(9, 33, 8, 130, 3, 1, 1, "hardswish", false, false, 2)));
  v.push_back(conv("conv3x3_grouped2_wide_16to64_7x100_res", same(16, 64, 7, 100, 3, 1, 2, "relu", true)));
  v.push_back(conv("conv5x5_wide_3to40_6x130", same(3, 40, 6, 130, 5, 1, 1, "gelu")));
  v.push_back(conv("conv3x3_blend_6to5_5x7", same(6, 5, 5, 7, 3, 1, 1, "hardsigmoid", false, true)));
  v.push_back(conv("conv3x3_blendres_6to5_5x7", same(6, 5, 5, 7, 3, 1, 1, "sigmoid", true, true)));
  v.push_back(conv("conv3x3_960to13_3x5", same(960, 13, 3, 5, 3, 1, 1, "gelu_tanh")));
  v.push_back(conv("conv7x7_s2_4to6_15x17_nobias", same(4, 6, 15, 17, 7, 2, 1, "relu", false, false, 1, false)));
  v.push_back(conv("conv3x3_40to48_9x13", same(40, 48, 9, 13, 3, 1, 1, "relu")));
  v.push_back(conv("conv3x3_oddK_15to33_11x7_res", same(15, 33, 11, 7, 3, 1, 1, "hardswish", true)));
  // padding lanes after an activation with act(0) != 0
  v.push_back(conv("conv3x3_17to7_5x39_hardsigmoid_res", same(17, 7, 5, 39, 3, 1, 1, "hardsigmoid", true)));
  // Winograd F(4x4, 3x3): odd channel counts, partial edge tiles, tile blocks that span tile rows,
  // every epilogue, and a deep reduction (480 input channels) for the FP32 bound.
  v.push_back(conv("wino3x3_33to35_13x17_res", same(33, 35, 13, 17, 3, 1, 1, "hardswish", true)));
  v.push_back(conv("wino3x3_37to40_9x101_blend", same(37, 40, 9, 101, 3, 1, 1, "sigmoid", false, true)));
  v.push_back(conv("wino3x3_64to33_27x29_nobias", same(64, 33, 27, 29, 3, 1, 1, "relu", false, false, 1, false)));
  // 8-31 channels (8: the fewest Winograd takes), partial output-channel blocks
  v.push_back(conv("wino3x3_narrow_8to8_9x101", same(8, 8, 9, 101, 3, 1, 1, "relu")));
  v.push_back(conv("wino3x3_narrow_12to9_13x37_res", same(12, 9, 13, 37, 3, 1, 1, "hardsigmoid", true)));
  v.push_back(conv("wino3x3_narrow_9to24_10x33_blend", same(9, 24, 10, 33, 3, 1, 1, "relu", false, true)));
  v.push_back(conv("wino3x3_narrow_40to17_13x37_res", same(40, 17, 13, 37, 3, 1, 1, "relu", true)));
  v.push_back(conv("wino3x3_narrow_48to16_10x33", same(48, 16, 10, 33, 3, 1, 1, "hardswish")));
  v.push_back(conv("wino3x3_narrow_16to16_9x101_blend", same(16, 16, 9, 101, 3, 1, 1, "sigmoid", false, true)));
  {
    // CPU only: Vulkan has no Winograd path, and its FP16-arithmetic run of a 4,320-deep reduction
    // over this many outputs sits at its bound (2.15e-2 against 2e-2); the 7x9 case below gives Vulkan
    // the same reduction.
    Case c = conv("wino3x3_480to48_15x17_blendres", same(480, 48, 15, 17, 3, 1, 1, "gelu", true, true));
    c.vulkan = false;
    v.push_back(std::move(c));
  }
  // tile blocks of 1 and 2 vectors of tiles (16 and 30 tiles: LiteViLNet's 12x39 deep maps), with
  // more output-channel blocks than threads (the shared input transform)
  v.push_back(conv("wino3x3_48to72_16x16", same(48, 72, 16, 16, 3, 1, 1, "relu")));
  v.push_back(conv("wino3x3_96to136_12x39_res", same(96, 136, 12, 39, 3, 1, 1, "hardswish", true)));
  // 3 tile blocks, the last of 24 tiles (fewer than two per thread: the shared transform, block by block)
  v.push_back(conv("wino3x3_33to37_21x78_res", same(33, 37, 21, 78, 3, 1, 1, "relu", true)));
  // below 16 tiles the GEMM conv takes it, also with a deep reduction
  v.push_back(conv("conv3x3_480to48_7x9_blendres", same(480, 48, 7, 9, 3, 1, 1, "gelu", true, true)));
  // pointwise
  v.push_back(conv("pointwise_96to40_7x9_blend", same(96, 40, 7, 9, 1, 1, 1, "sigmoid", false, true)));
  v.push_back(conv("pointwise_13to24_17x23", same(13, 24, 17, 23, 1, 1, 1, "relu")));
  v.push_back(conv("pointwise_3to13_5x11_res", same(3, 13, 5, 11, 1, 1, 1, "relu", true)));
  v.push_back(conv("pointwise_24to3_9x31_res", same(24, 3, 9, 31, 1, 1, 1, "none", true)));
  v.push_back(conv("pointwise_960to13_3x5", same(960, 13, 3, 5, 1, 1, 1, "hardswish")));
  // packed FP32 weights over 256 KB: several pixel tiles per work item (4 + a
  // masked 29-pixel one at 13x17, conv_tile_group)
  v.push_back(conv("pointwise_480to301_13x17_res", same(480, 301, 13, 17, 1, 1, 1, "hardswish", true)));
  v.push_back(conv("pointwise_24to960_3x5_nobias", same(24, 960, 3, 5, 1, 1, 1, "gelu", false, false, 1, false)));
  v.push_back(conv("pointwise_s2_8to5_9x11", same(8, 5, 9, 11, 1, 2, 1, "relu")));
  // depthwise (interior fast paths need rows wider than 4 vectors)
  for (int64_t k : {3, 5, 7})
    for (int64_t s : {1, 2}) {
      v.push_back(conv(fmt::format("dw{}x{}_s{}_13_9x11", k, k, s), same(13, 13, 9, 11, k, s, 13, "relu")));
      v.push_back(conv(fmt::format("dw{}x{}_s{}_24_8x151", k, k, s), same(24, 24, 8, 151, k, s, 24, k == 7 ? "gelu" : "hardswish", s == 1)));
    }
  // stride 2 on even widths: the interior's unmasked stride-2 loads read one element past their last
  // tap, which must stay inside the row
  for (int64_t k : {3, 5, 7}) v.push_back(conv(fmt::format("dw{}x{}_s2_16_7x160", k, k), same(16, 16, 7, 160, k, 2, 16, "relu")));
  v.push_back(conv("dw3x3_dil2_5_9x70", same(5, 5, 9, 70, 3, 1, 5, "none", false, false, 2)));
  v.push_back(conv("dw5x5_s2_40_15x11_blend", same(40, 40, 15, 11, 5, 2, 40, "relu", true, true)));
  v.push_back(conv("dw7x7_128_12x39_nobias", same(128, 128, 12, 39, 7, 1, 128, "gelu", false, false, 1, false)));
  // rows wider than the depthwise row buffer (1024 outputs): the epilogue runs segment by segment
  v.push_back(conv("dw3x3_3_3x2085_res", same(3, 3, 3, 2085, 3, 1, 3, "hardswish", true)));
  v.push_back(conv("dw5x5_s2_2_5x2110_blend", same(2, 2, 5, 2110, 5, 2, 2, "relu", false, true)));
  // Conv1d (ECA's channel conv): as FusedConv, and as the plain Conv op an importer leaves
  v.push_back({"conv1d_k3_13", [] {
                 Builder b;
                 return b.done(OpType::FusedConv, {b.in({1, 1, 13}), b.w({1, 1, 3})},
                               {{"pads", std::vector<int64_t>{1, 1}}, {"strides", std::vector<int64_t>{1}}, {"activation", std::string("none")}});
               }});
  v.push_back({"conv1d_plain_k5_480", [] {
                 Builder b;
                 return b.done(OpType::Conv, {b.in({1, 1, 480}), b.w({1, 1, 5})},
                               {{"kernel_shape", std::vector<int64_t>{5}}, {"pads", std::vector<int64_t>{2, 2}}});
               }});
  // every activation of the op table as a conv epilogue (a backend the table marks unsupported skips it)
  for (const auto& a : ir::all_activations()) {
    Case c = conv(fmt::format("conv3x3_13to11_7x9_act_{}", a.name), {13, 11, 7, 9, 3, 1, 1, 1, 1, a.name, true, false, false, 0.3f, 0.4f});
    c.cpu = a.cpu;
    c.vulkan = a.vulkan;
    v.push_back(std::move(c));
  }
}

}  // namespace vilrt::conformance
