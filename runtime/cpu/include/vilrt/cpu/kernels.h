// vilrt/cpu/kernels.h — the CPU kernels as standalone functions over explicit descriptors.
//
// One KernelTable per ISA level (scalar, avx2, avx512), each compiled in its own translation unit
// with its own -m flags and chosen at run time (isa.h). The plan-executing backend (src/cpu_backend.cpp,
// through the ops of src/ops/) turns plan kernels into these descriptors at engine load (weights
// repacked there); tests call them through single-kernel plans and compare with ref::run_node.
//
// Conventions: activations are planes — element (n, c, h, w) of a Planes lives at
// p + n*sn + c*sc + h*W + w elements of dtype dt (rows dense, so a channel slice of a concat buffer
// is a Planes too). Strided tensors address a rank-6 logical index with per-dim element strides (0
// = broadcast). All arithmetic is FP32; FP16 storage is converted on load/store (F16C).
// Thread-safety: pure functions over caller memory; parallelism through Exec::pool. No allocation:
// per-thread scratch comes from Exec::scratch (sizes from the *_scratch_floats helpers).
#pragma once

#include <cstdint>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/cpu/thread_pool.h"
#include "vilrt/runtime/backend.h"

namespace vilrt::cpu {

using plan::Activation;
using plan::DType;

struct Act {
  Activation kind = Activation::None;
  float alpha = 0.f, beta = 0.f;  // HardSigmoid's (the binders fill them from the op table)
};

struct Planes {
  void* p = nullptr;
  DType dt = DType::F32;
  int64_t sn = 0, sc = 0;
};

constexpr int kMaxRank = 6;
struct Strided {
  void* p = nullptr;
  DType dt = DType::F32;
  int64_t st[kMaxRank] = {0, 0, 0, 0, 0, 0};
};

struct Exec {
  ThreadPool* pool = nullptr;
  float* const* scratch = nullptr;  // one buffer per pool thread
  int64_t scratch_floats = 0;       // floats in each
};

struct ConvDesc {
  int64_t n = 1, cin = 1, h = 1, w = 1, cout = 1, oh = 1, ow = 1;
  int kh = 1, kw = 1, sh = 1, sw = 1, pt = 0, pl = 0, dh = 1, dw = 1, groups = 1;
  Act act;
  bool has_res = false, has_blend = false;  // epilogue: v = act(conv + bias); blend; v += res
};

// Weights repacked for the GEMM conv: per group, per block of `mr` output channels, [K][mr] with K =
// (Cin/groups)*kh*kw in (c, kh, kw) order; rows past Cout/groups are zero. bias[g][cblocks*mr].
struct PackedConv {
  const float* a = nullptr;
  const float* bias = nullptr;
  int mr = 8;
  int64_t k = 0, cblocks = 0;
};

struct ConvArgs {
  Planes x, y, res, blend_a, blend_b;
  // conv_dw only, or null: each work item's sum of the values it stores (after the epilogue, FP32),
  // pool[(image * cout + channel) * row_blocks + row block] with row_blocks = dw_row_blocks(d, threads)
  // (the squeeze-excite pooling, done in the producer's epilogue; summed in that order: deterministic).
  float* pool = nullptr;
};
// The depthwise conv's work items: output rows per item and items per plane (planes = n * cout; a
// plane is split into row blocks only when there are fewer than 8 per thread).
constexpr int64_t dw_rows_per_item(const ConvDesc& d, int threads) {
  const int64_t planes = d.n * d.cout;
  if (planes >= 8 * int64_t(threads)) return d.oh;
  const int64_t rb = d.oh * planes / (8 * int64_t(threads));
  return rb < 1 ? 1 : rb;
}
constexpr int64_t dw_row_blocks(const ConvDesc& d, int threads) {
  const int64_t rb = dw_rows_per_item(d, threads);
  return (d.oh + rb - 1) / rb;
}

// Element-wise codes of the op table (ir/include/vilrt/ir/ops.def): UnaryOp = an activation, Erf or
// Sqrt; BinaryOp = Add, Sub, Mul, Div or Pow.
using UnaryOp = ir::EwCode;
using BinaryOp = ir::EwCode;

struct ResizeTables {  // per output coordinate: source indices and weight of the second
  const int32_t *y0, *y1, *x0, *x1;
  const float *wy, *wx;
  bool up2x = false;  // the x table is the half-pixel x2 pattern: the horizontal pass runs on vectors
};

struct KernelTable {
  rt::CpuIsa isa;
  int conv_mr;  // output channels per packed weight block
  int conv_nt;  // output pixels per GEMM tile
  int vec;      // floats per vector

  // Dense / grouped conv as a blocked GEMM (implicit im2col, fused epilogue). Scratch: conv_scratch_floats.
  void (*conv_gemm)(const ConvDesc&, const PackedConv&, const ConvArgs&, const Exec&);
  // Depthwise conv (groups == Cin == Cout), weights [C][kh*kw], bias [C] (zeros when absent).
  void (*conv_dw)(const ConvDesc&, const float* w, const float* bias, const ConvArgs&, const Exec&);

  void (*unary)(UnaryOp, const Act&, const Strided& x, const Strided& y, const int64_t* dims, const Exec&);
  void (*binary)(BinaryOp, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec&);
  // y = g*a + (1-g)*b
  void (*gate_blend)(const Strided& g, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec&);
  // y[...] = x[...] with dtype conversion
  void (*copy)(const Strided& x, const Strided& y, const int64_t* dims, const Exec&);
  // y[n,c] = x[n,c,:]*scale[c] + shift[c] over hw elements (eval BatchNorm)
  void (*channel_affine)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* scale, const float* shift, const Exec&);
  // y[n,c] = mean of plane (hw elements); y addressed as planes with hw 1
  void (*global_avg_pool)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const Exec&);
  // y[o, i] = mean_m x[o, m, i]; x: (so, sm, 1 along i), y: (yo, 1 along i). inner == 1: row means.
  void (*reduce_mean3)(const Strided& x, const Strided& y, int64_t outer, int64_t mid, int64_t inner, const Exec&);
  // softmax / layer norm over contiguous rows of length len; row r at p + r*st[0]
  void (*softmax_rows)(const Strided& x, const Strided& y, int64_t rows, int64_t len, const Exec&);
  void (*layer_norm_rows)(const Strided& x, const Strided& y, int64_t rows, int64_t len, float eps, const float* scale, const float* bias, const Exec&);
  // batched y[b,i,j] = sum_k a[b,i,k] * bm[b,k,j]; strides st[0..2] = (batch, row, col)
  void (*matmul)(const Strided& a, const Strided& bm, const Strided& y, int64_t batch, int64_t m, int64_t k, int64_t n, const Exec&);
  // y[i, j] = alpha * dot(a[i, :], bt[j, :]) + beta * c[j] (c may be null); a rows st[0], y rows st[0]
  void (*gemm_bt)(const Strided& a, const float* bt, const float* c, float alpha, float beta, const Strided& y, int64_t m, int64_t k, int64_t n, const Exec&);
  // bilinear (or nearest when nearest) resize over planes
  void (*resize)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t h, int64_t w, int64_t oh, int64_t ow,
                 const ResizeTables& t, bool nearest, const Exec&);
  // Fused attention blocks; scratch sizes from the helpers below.
  void (*squeeze_excite)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1,
                         const float* w2, const float* b2, const Act& act, const Act& gate, const Exec&);
  void (*eca)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* w, int64_t k, int64_t pad, const Exec&);
  void (*coord_attention)(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t h, int64_t w, int64_t m, const float* w1,
                          const float* b1, const float* wh, const float* bh, const float* ww, const float* bw, const Act& act, const Exec&);
  // q: [B, D] (row stride qs), k/v: [B, D, N] as planes with hw = N; y: [B, D]
  void (*global_query_attention)(const Strided& q, const Planes& k, const Planes& v, const Strided& y, int64_t b, int64_t d, int64_t n,
                                 float scale, const Exec&);
  // A 1x1 stride-1 conv or a row-mode dense conv (pw_dw_dense; pw, packed weights pk, args pa: x in, y
  // unused) feeding a depthwise conv (dw,
  // weights [C][k*k], bias, args da: y out, res/blend): fused by row bands, the intermediate in scratch
  // (pw_dw_scratch_floats). With a project 1x1 conv (pj: direct, packed weights pjk, args pja: y out,
  // res/blend; da's y unused, dw without res/blend) the depthwise output of each band goes to scratch
  // too and the project conv runs on it: the expand -> depthwise -> project block as one op. A
  // project residual whose binding is the producer's output (pja's res.p null, dw stride 1, same
  // size) is read from the band's scratch rows: MobileNetV3's stem and first block as one op.
  void (*pw_dw)(const ConvDesc& pw, const PackedConv& pk, const ConvDesc& dw, const float* dw_w, const float* dw_b, const ConvArgs& pa,
                const ConvArgs& da, const ConvDesc* pj, const PackedConv* pjk, const ConvArgs* pja, const Exec&);
  // Winograd F(4x4, 3x3) for dense stride-1 3x3 convs (winograd_eligible): weights transformed by
  // pack_winograd, scratch winograd_scratch_floats.
  void (*conv_winograd)(const ConvDesc&, const PackedConv&, const ConvArgs&, const Exec&);
  // Squeeze-excite over x (c planes of hw, one image) feeding a direct 1x1 conv (pw, packed weights
  // pk; pa: y, res, blend): the SE scale s[k] is folded into a per-run copy of the conv's weights
  // (column k times s[k]) in scratch (se_pw_scratch_floats), so the scaled tensor is never written.
  // psum (or null: x is pooled here): x's plane sums as row-block partials, psum[c * row_blocks + rb]
  // (ConvArgs::pool of the depthwise conv that wrote x).
  void (*se_pw)(const Planes& x, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1, const float* w2, const float* b2,
                const Act& act, const Act& gate, const ConvDesc& pw, const PackedConv& pk, const ConvArgs& pa, const float* psum,
                int64_t row_blocks, const Exec&);
};

const KernelTable& kernel_table(rt::CpuIsa isa);  // isa must be supported (select_isa)

// The BF16 dot-product GEMM conv (AVX-512 + avx512_bf16): weights in PackedConv::a as BF16 pairs
// [g][cblock][ceil(K/2)][mr][2] (pack_conv_bf16), scratch conv_bf16_scratch_floats.
using ConvFn = void (*)(const ConvDesc&, const PackedConv&, const ConvArgs&, const Exec&);
ConvFn conv_gemm_bf16_avx512();  // nullptr in builds for other architectures
int64_t conv_bf16_scratch_floats(const KernelTable& t, const ConvDesc& d);
// Round-to-nearest-even FP32 -> BF16 (as vcvtne2ps2bf16 does for finite values).
uint16_t float_to_bf16(float f);
const KernelTable& kernel_table_scalar();
const KernelTable& kernel_table_avx2();
const KernelTable& kernel_table_avx512();
const KernelTable& kernel_table_neon();       // aarch64 builds only
const KernelTable& kernel_table_neon_fp16();  // aarch64 builds only

// A direct 1x1 conv: stride 1, no padding, the same size out (any groups): B is the input planes.
constexpr bool conv_direct_1x1(const ConvDesc& d) {
  return d.kh == 1 && d.kw == 1 && d.sh == 1 && d.sw == 1 && d.pt == 0 && d.pl == 0 && d.oh == d.h && d.ow == d.w;
}
// Per-thread scratch (floats) the kernels need.
int64_t conv_scratch_floats(const KernelTable& t, const ConvDesc& d);
// Pixel tiles per work item of a 1x1 GEMM conv whose packed weights (a_bytes) outgrow L2: each
// output-channel block's weights run over all of them while hot (they stream from L3 once per
// group, not once per tile); up to 4 tiles, whose B (b_tile_bytes each) stays within about 512 KB.
constexpr int64_t conv_tile_group(int64_t a_bytes, int64_t b_tile_bytes) {
  if (a_bytes <= (int64_t(256) << 10)) return 1;
  const int64_t g = (int64_t(512) << 10) / b_tile_bytes;
  return g < 1 ? 1 : g > 4 ? 4 : g;
}
// The GEMM convs' row path (FP32 and BF16): stride-1 convs other than the flat 1x1 over rows of at
// least two tiles of nt pixels, kernel width <= 8; each tile reads a window of its input rows.
constexpr bool conv_rowmode(const ConvDesc& d, int64_t nt) {
  return !conv_direct_1x1(d) && d.sh == 1 && d.sw == 1 && d.kw <= 8 && d.ow >= 2 * nt;
}
// The FP32 row path also takes column stride 2 (LiteViLNet's 3-channel stems, whose im2col panel
// cost more than their GEMM): each window row then holds the input row's even and odd columns as two
// phases, so that every kw tap is a contiguous run of one phase. Not the BF16 path's.
constexpr bool conv_rowmode_s2(const ConvDesc& d, int64_t nt) { return d.sw == 2 && d.kw <= 8 && d.ow >= 2 * nt; }
// Floats per input row of the GEMM conv's row-path window: a tile of nt outputs plus the kw halo,
// rounded up to whole vectors of vw (stride 2: two such phases, each of nt plus half the halo).
constexpr int64_t conv_window_width(int64_t nt, int64_t vw, const ConvDesc& d) {
  if (d.sw == 2) return 2 * ((nt + int64_t(d.kw - 1) * d.dw / 2 + vw - 1) / vw * vw);
  return (nt + int64_t(d.kw - 1) * d.dw + vw - 1) / vw * vw;
}
int64_t winograd_scratch_floats(const KernelTable& t, const ConvDesc& d);

// Winograd F(4x4, 3x3): which convs it takes (dense, groups 1, 3x3, stride 1, dilation 1, at least
// kWinogradMinChannels input and output channels: the crossover measured in bench/cpu, BM_Wino; at
// least kWinogradMinTiles 4x4 output tiles: the tile GEMM runs across tiles, so a smaller map leaves
// most of a vector idle and the GEMM conv, across pixels, wins), and the weight transform
// U = G g G^T into PackedConv layout [36][cblocks][cin][mr] (w: [cout][cin][3][3]).
// 8 channels: BM_Wino, 1 thread, GEMM against Winograd, min (median) of 8 alternating runs on a
// loaded host: 8 -> 8 at 192x624 1.51 -> 1.00 (1.55 -> 1.06) ms, 8 -> 16 at 192x624 2.35 -> 1.67
// (2.47 -> 1.76), 12 -> 12 at 96x312 0.87 -> 0.45, 12 -> 24 at 96x312 1.17 -> 0.61 (LiteViLNet's
// msfm.0 and msfm.1 3x3s); earlier, 16 -> 16 at 192x624 4.58 -> 4.24 and 24 -> 24 at 96x312
// 2.20 -> 1.56. (Before the input transform's next-channel prefetch the crossover was 32.)
constexpr int64_t kWinogradMinChannels = 8;
constexpr int64_t kWinogradMinTiles = 16;
// Output-channel blocks whose 36 tile GEMMs run position by position over one transformed-input
// panel (kept in L2 across the group) before their output transforms.
constexpr int64_t kWinogradGroup = 8;
bool winograd_eligible(const ConvDesc& d);
std::vector<float> pack_winograd(const float* w, int64_t cout, int64_t cin, int mr);
int64_t resize_scratch_floats(int64_t w, int64_t ow);
// The fused producer -> depthwise op: the producer is a direct 1x1 conv (pointwise -> depthwise) or a
// dense conv the GEMM conv runs by rows (conv_rowmode / conv_rowmode_s2: the stem 3x3 s2 feeding
// MobileNetV3's first depthwise), which fills a window of window_floats per tile.
constexpr bool pw_dw_dense(const ConvDesc& pw) { return !conv_direct_1x1(pw); }
constexpr int64_t pw_dw_window_floats(int64_t nt, int64_t vw, const ConvDesc& pw) {
  return pw_dw_dense(pw) ? (pw.cin / pw.groups * pw.kh * conv_window_width(nt, vw, pw) + 15) / 16 * 16 : 0;
}
// Its band geometry: `band_rows` depthwise output rows per band, `rows` producer output rows held per
// channel, `group` channel blocks of mr per band. With a project conv every channel block is in the
// one group (the project reads all channels of a pixel) and the band shrinks to fit the scratch
// budget; fits is false where even one row does not. win: the producer's window (pw_dw_window_floats).
struct PwDwGeometry {
  int64_t band_rows, rows, group;
  bool fits;
};
constexpr int64_t kPwDwScratchFloats = 384 * 1024 / 4;  // per thread, pw->dw
constexpr int64_t kPwDwPwScratchFloats = 640 * 1024 / 4;  // per thread, with the project conv (L2 is 1 MB on Zen 5)
constexpr PwDwGeometry pw_dw_geometry(int64_t mr, const ConvDesc& pw, const ConvDesc& dw, bool project, int64_t win = 0) {
  const int64_t cb = (pw.cout + mr - 1) / mr;
  if (!project) {
    const int64_t rb = dw.sh == 1 ? 4 : 2, rows = (rb - 1) * dw.sh + dw.kh;
    const int64_t g = (kPwDwScratchFloats - win) / (mr * rows * pw.ow);
    return {rb, rows, g < 1 ? 1 : g > cb ? cb : g, true};
  }
  for (int64_t rb = dw.sh == 1 ? 4 : 2; rb >= 1; --rb) {
    const int64_t rows = (rb - 1) * dw.sh + dw.kh;
    if (cb * mr * (rows * pw.ow + rb * dw.ow) + win + 64 <= kPwDwPwScratchFloats) return {rb, rows, cb, true};
  }
  return {1, dw.kh, cb, false};
}
int64_t pw_dw_scratch_floats(const KernelTable& t, const ConvDesc& pw, const ConvDesc& dw, bool project);
// Depthwise output rows up to this wide take the narrow-plane path (a work item's rows copied, with a
// zero halo, to a stack buffer); the pw->dw fusion leaves such pairs unfused (ops/fusion.cpp).
constexpr int64_t kDwNarrowMax = 128;
int64_t se_scratch_floats(int64_t c, int64_t s);
// se_pw: the SE's pooled, hidden and scale vectors, then the scaled weights (64-byte aligned).
constexpr int64_t se_pw_weights_offset(int64_t c, int64_t s) { return (2 * c + s + 64 + 15) / 16 * 16; }
constexpr int64_t se_pw_scratch_floats(int64_t c, int64_t s, const PackedConv& pk) {
  return se_pw_weights_offset(c, s) + pk.cblocks * pk.k * pk.mr + 64;
}
// With the producing depthwise conv in the op: its row-block sums (at most c * oh) after the above.
constexpr int64_t se_pw_pool_offset(int64_t c, int64_t s, const PackedConv& pk) { return (se_pw_scratch_floats(c, s, pk) + 15) / 16 * 16; }
int64_t eca_scratch_floats(int64_t c);
int64_t ca_scratch_floats(int64_t c, int64_t h, int64_t w, int64_t m);
int64_t gqa_scratch_floats(int64_t d, int64_t n, int threads);

}  // namespace vilrt::cpu
