// SIMD layer, aarch64 levels 'neon' and 'neon-fp16': the struct V of simd.h over 128-bit ASIMD
// (float32x4_t, masks as uint32x4_t with all-ones lanes, FP16 storage through vcvt_f32_f16 /
// vcvt_f16_f32). Included by simd.h only, in translation units defining VILRT_CPU_ISA_NEON (built
// for aarch64 alone; the neon-fp16 unit adds -march=armv8.2-a+fp16+dotprod). ASIMD has no masked
// loads: a partial mask goes through a zeroed stack copy, so masked-off lanes are never read.
#pragma once

#include <arm_neon.h>

#include <cstdint>
#include <cstring>

namespace {

using half_t = uint16_t;  // FP16 storage

struct V {
  using R = float32x4_t;
  using M = uint32x4_t;
  static constexpr int W = 4;
  static R zero() { return vdupq_n_f32(0.f); }
  static R set1(float f) { return vdupq_n_f32(f); }
  static R load(const float* p) { return vld1q_f32(p); }
  static R load(const half_t* p) { return vcvt_f32_f16(vreinterpret_f16_u16(vld1_u16(p))); }
  static bool all(M m) { return vminvq_u32(m) != 0; }
  static R load(M m, const float* p) {
    if (all(m)) return vld1q_f32(p);
    alignas(16) uint32_t mk[4];
    vst1q_u32(mk, m);
    alignas(16) float t[4] = {0.f, 0.f, 0.f, 0.f};
    for (int i = 0; i < 4; ++i)
      if (mk[i]) t[i] = p[i];
    return vld1q_f32(t);
  }
  static R load(M m, const half_t* p) {
    if (all(m)) return load(p);
    alignas(16) uint32_t mk[4];
    vst1q_u32(mk, m);
    alignas(8) half_t t[4] = {0, 0, 0, 0};
    for (int i = 0; i < 4; ++i)
      if (mk[i]) t[i] = p[i];
    return load(static_cast<const half_t*>(t));
  }
  static void store(float* p, R v) { vst1q_f32(p, v); }
  static void store(half_t* p, R v) { vst1_u16(p, vreinterpret_u16_f16(vcvt_f16_f32(v))); }  // round to nearest even
  static void store(M m, float* p, R v) {
    if (all(m)) return vst1q_f32(p, v);
    alignas(16) uint32_t mk[4];
    alignas(16) float t[4];
    vst1q_u32(mk, m);
    vst1q_f32(t, v);
    for (int i = 0; i < 4; ++i)
      if (mk[i]) p[i] = t[i];
  }
  static void store(M m, half_t* p, R v) {
    if (all(m)) return store(p, v);
    alignas(16) uint32_t mk[4];
    alignas(8) half_t t[4];
    vst1q_u32(mk, m);
    store(static_cast<half_t*>(t), v);
    for (int i = 0; i < 4; ++i)
      if (mk[i]) p[i] = t[i];
  }
  // Lanes l with lo <= l < hi.
  static M range(int lo, int hi) {
    static const int32_t kIdx[4] = {0, 1, 2, 3};
    const int32x4_t i = vld1q_s32(kIdx);
    return vandq_u32(vcgeq_s32(i, vdupq_n_s32(lo)), vcltq_s32(i, vdupq_n_s32(hi)));
  }
  static M first(int n) { return range(0, n); }
  static R add(R a, R b) { return vaddq_f32(a, b); }
  static R sub(R a, R b) { return vsubq_f32(a, b); }
  static R mul(R a, R b) { return vmulq_f32(a, b); }
  static R div(R a, R b) { return vdivq_f32(a, b); }
  static R fma(R a, R b, R c) { return vfmaq_f32(c, a, b); }   // a*b + c, fused
  static R fnma(R a, R b, R c) { return vfmsq_f32(c, a, b); }  // c - a*b, fused
  // a > b ? a : b (and a < b ? a : b), as the other levels: a NaN operand gives b.
  static R max(R a, R b) { return vbslq_f32(vcgtq_f32(a, b), a, b); }
  static R min(R a, R b) { return vbslq_f32(vcltq_f32(a, b), a, b); }
  static R sqrt(R a) { return vsqrtq_f32(a); }
  static R abs(R a) { return vabsq_f32(a); }
  static R round(R a) { return vrndnq_f32(a); }  // to nearest even, as nearbyint
  static R pow2i(R n) {  // 2^n for integral n in [-126, 127]
    return vreinterpretq_f32_s32(vshlq_n_s32(vaddq_s32(vcvtnq_s32_f32(n), vdupq_n_s32(127)), 23));
  }
  static R copysign(R mag, R sgn) { return vbslq_f32(vdupq_n_u32(0x80000000u), sgn, mag); }
  static float sum(R a) { return vaddvq_f32(a); }
  static float hmax(R a) { return vmaxvq_f32(a); }
  // p[0], p[4], p[8], p[12] (reads p[0 .. 16)).
  static R load_s4(const float* p) { return vld4q_f32(p).val[0]; }
  static void deinterleave(R a, R b, R& e, R& o) {  // e = a0 a2 b0 b2, o = a1 a3 b1 b3
    e = vuzp1q_f32(a, b);
    o = vuzp2q_f32(a, b);
  }
  template <int S>
  static R shift_lanes(R lo, R hi) {  // lanes S .. 3 of lo, then 0 .. S-1 of hi (0 <= S < 4)
    if constexpr (S == 0) return lo;
    else return vextq_f32(lo, hi, S);
  }
  // o[j] = p[j], p[4 + j], p[8 + j], p[12 + j] for j < 6 (reads p[0 .. 18)): phases 0-3 by one
  // 4-way deinterleaving load, 4 and 5 as 0 and 1 one lane on.
  static void load_s4x6(const float* p, R (&o)[6]) {
    const float32x4x4_t v = vld4q_f32(p);
    for (int j = 0; j < 4; ++j) o[j] = v.val[j];
    o[4] = vextq_f32(v.val[0], vdupq_n_f32(p[16]), 1);
    o[5] = vextq_f32(v.val[1], vdupq_n_f32(p[17]), 1);
  }
  // p[0 .. 8) = e0 o0 e1 o1 ...
  static void store_interleave(float* p, R e, R o) { vst2q_f32(p, (float32x4x2_t{{e, o}})); }
  // Even-indexed elements of p[0 .. 8), all of which may be read.
  template <typename T>
  static R load_s2_all(const T* p) { return load_s2(first(W), p); }
  // Even-indexed elements of p[0 .. 2W) (stride-2 loads); m selects valid pairs' lanes.
  static R load_s2(M m, const float* p) {
    if (all(m)) return vld2q_f32(p).val[0];
    alignas(16) uint32_t mk[4];
    vst1q_u32(mk, m);
    alignas(16) float t[4] = {0.f, 0.f, 0.f, 0.f};
    for (int i = 0; i < 4; ++i)
      if (mk[i]) t[i] = p[2 * i];
    return vld1q_f32(t);
  }
  static R load_s2(M m, const half_t* p) {
    if (all(m)) return vcvt_f32_f16(vreinterpret_f16_u16(vld2_u16(p).val[0]));
    alignas(16) uint32_t mk[4];
    vst1q_u32(mk, m);
    alignas(8) half_t t[4] = {0, 0, 0, 0};
    for (int i = 0; i < 4; ++i)
      if (mk[i]) t[i] = p[2 * i];
    return load(static_cast<const half_t*>(t));
  }
};

// Scalar binary16 conversion with the native instructions (fcvt through __fp16).
inline float h2f(half_t h) {
  __fp16 x;
  std::memcpy(&x, &h, 2);
  return float(x);
}
inline half_t f2h(float f) {
  const __fp16 x = __fp16(f);
  half_t h;
  std::memcpy(&h, &x, 2);
  return h;
}

}  // namespace
