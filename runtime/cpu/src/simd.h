// SIMD layer for the CPU kernels: one vector type per ISA level with the same static interface.
// Included by exactly one translation unit per level (kernels_<isa>.cpp), each compiled with its
// own -m flags and defining VILRT_CPU_ISA_AVX512 / _AVX2 / _NEON / _SCALAR first (NEON: simd_neon.h). Everything here has
// internal linkage (anonymous namespace), so the per-level copies never meet at link time.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(VILRT_CPU_ISA_AVX512) || defined(VILRT_CPU_ISA_AVX2)
#include <immintrin.h>
#endif

#include "vilrt/plan/half.h"

namespace {

using half_t = uint16_t;  // FP16 storage

#if defined(VILRT_CPU_ISA_NEON)
}  // namespace
#include "simd_neon.h"
namespace {
#elif defined(VILRT_CPU_ISA_AVX512)
struct V {
  using R = __m512;
  using M = __mmask16;
  static constexpr int W = 16;
  static R zero() { return _mm512_setzero_ps(); }
  static R set1(float f) { return _mm512_set1_ps(f); }
  static R load(const float* p) { return _mm512_loadu_ps(p); }
  static R load(const half_t* p) { return _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p))); }
  static R load(M m, const float* p) { return _mm512_maskz_loadu_ps(m, p); }
  static R load(M m, const half_t* p) { return _mm512_cvtph_ps(_mm256_maskz_loadu_epi16(m, p)); }
  static void store(float* p, R v) { _mm512_storeu_ps(p, v); }
  static void store(half_t* p, R v) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), _mm512_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
  }
  static void store(M m, float* p, R v) { _mm512_mask_storeu_ps(p, m, v); }
  static void store(M m, half_t* p, R v) {
    _mm256_mask_storeu_epi16(p, m, _mm512_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
  }
  static M first(int n) { return n >= 16 ? M(0xFFFF) : M((1u << (n < 0 ? 0 : n)) - 1u); }
  // Lanes l with lo <= l < hi.
  static M range(int lo, int hi) { return M(first(hi) & ~first(lo)); }
  static R add(R a, R b) { return _mm512_add_ps(a, b); }
  static R sub(R a, R b) { return _mm512_sub_ps(a, b); }
  static R mul(R a, R b) { return _mm512_mul_ps(a, b); }
  static R div(R a, R b) { return _mm512_div_ps(a, b); }
  static R fma(R a, R b, R c) { return _mm512_fmadd_ps(a, b, c); }
  static R fnma(R a, R b, R c) { return _mm512_fnmadd_ps(a, b, c); }  // c - a*b
  static R max(R a, R b) { return _mm512_max_ps(a, b); }
  static R min(R a, R b) { return _mm512_min_ps(a, b); }
  static R sqrt(R a) { return _mm512_sqrt_ps(a); }
  static R abs(R a) { return _mm512_abs_ps(a); }
  static R round(R a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
  static R pow2i(R n) {  // 2^n for integral n in [-126, 127]
    return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127)), 23));
  }
  static R copysign(R mag, R sgn) {
    const __m512i m = _mm512_set1_epi32(int(0x80000000u));
    return _mm512_castsi512_ps(_mm512_or_si512(_mm512_andnot_si512(m, _mm512_castps_si512(mag)),
                                               _mm512_and_si512(m, _mm512_castps_si512(sgn))));
  }
  static float sum(R a) { return _mm512_reduce_add_ps(a); }
  static float hmax(R a) { return _mm512_reduce_max_ps(a); }
  // Even-indexed elements of p[0 .. 2W), all of which may be read: two loads and a permute.
  template <typename T>
  static R load_s2_all(const T* p) {
    const __m512i idx = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    return _mm512_permutex2var_ps(load(p), idx, load(p + 16));
  }
  // Even-indexed elements of p[0 .. 2W) (stride-2 loads); m selects valid pairs' lanes.
  template <typename T>
  static R load_s2(M m, const T* p) {
    const M lo = M(m & 0xFF), hi = M((m >> 8) & 0xFF);
    const M mlo = _pdep_u32(lo, 0x5555u), mhi = _pdep_u32(hi, 0x5555u);
    const R a = load(M(mlo), p), b = load(M(mhi), p + 16);
    const __m512i idx = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    return _mm512_permutex2var_ps(a, idx, b);
  }
  // p[0 .. 2W) = e0 o0 e1 o1 ...: two permutes, two stores.
  static void store_interleave(float* p, R e, R o) {
    const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    const __m512i hi = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
    _mm512_storeu_ps(p, _mm512_permutex2var_ps(e, lo, o));
    _mm512_storeu_ps(p + 16, _mm512_permutex2var_ps(e, hi, o));
  }
  // p[0], p[4], ..., p[60] (reads p[0 .. 64)): the Winograd input gather of 4-pixel tile strides.
  static R load_s4(const float* p) {
    const __m512i idx = _mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 0, 0, 0, 0, 0, 0, 0, 0);
    const __m512 a = _mm512_permutex2var_ps(_mm512_loadu_ps(p), idx, _mm512_loadu_ps(p + 16));
    const __m512 b = _mm512_permutex2var_ps(_mm512_loadu_ps(p + 32), idx, _mm512_loadu_ps(p + 48));
    return _mm512_shuffle_f32x4(a, b, 0x44);  // a's low 256 bits, then b's
  }
  // e = a0 a2 ... b(W-2), o = a1 a3 ... b(W-1): the even and odd elements of the pair (a, b).
  static void deinterleave(R a, R b, R& e, R& o) {
    e = _mm512_permutex2var_ps(a, _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30), b);
    o = _mm512_permutex2var_ps(a, _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31), b);
  }
  // Lanes S .. W-1 of lo, then lanes 0 .. S-1 of hi (0 <= S < W).
  template <int S>
  static R shift_lanes(R lo, R hi) {
    if constexpr (S == 0) return lo;
    else return _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(hi), _mm512_castps_si512(lo), S));
  }
  // o[j] = p[j], p[4 + j], ..., p[60 + j] for j < 6 (reads p[0 .. 66)): a Winograd F(4, 3) tile row's
  // 6 patch columns for 16 tiles 4 apart. Phases 0-3 by two rounds of 2-way deinterleave, 4 and 5
  // as 0 and 1 one lane on (4 loads, 8 permutes, 2 aligns; six load_s4: 24 loads, 18 shuffles).
  static void load_s4x6(const float* p, R (&o)[6]) {
    const __m512i ev = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    const __m512i od = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
    const R a = _mm512_loadu_ps(p), b = _mm512_loadu_ps(p + 16), c = _mm512_loadu_ps(p + 32), d = _mm512_loadu_ps(p + 48);
    const R e0 = _mm512_permutex2var_ps(a, ev, b), o0 = _mm512_permutex2var_ps(a, od, b);  // phases 0, 2 | 1, 3 of 0-7
    const R e1 = _mm512_permutex2var_ps(c, ev, d), o1 = _mm512_permutex2var_ps(c, od, d);  // of 8-15
    o[0] = _mm512_permutex2var_ps(e0, ev, e1);
    o[2] = _mm512_permutex2var_ps(e0, od, e1);
    o[1] = _mm512_permutex2var_ps(o0, ev, o1);
    o[3] = _mm512_permutex2var_ps(o0, od, o1);
    o[4] = _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(_mm512_set1_ps(p[64])), _mm512_castps_si512(o[0]), 1));
    o[5] = _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(_mm512_set1_ps(p[65])), _mm512_castps_si512(o[1]), 1));
  }
};
#elif defined(VILRT_CPU_ISA_AVX2)
struct V {
  using R = __m256;
  using M = __m256i;
  static constexpr int W = 8;
  static R zero() { return _mm256_setzero_ps(); }
  static R set1(float f) { return _mm256_set1_ps(f); }
  static R load(const float* p) { return _mm256_loadu_ps(p); }
  static R load(const half_t* p) { return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))); }
  static R load(M m, const float* p) { return _mm256_maskload_ps(p, m); }
  static R load(M m, const half_t* p) {
    alignas(32) int32_t mk[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(mk), m);
    alignas(16) half_t t[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 8; ++i)
      if (mk[i]) t[i] = p[i];
    return _mm256_cvtph_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(t)));
  }
  static void store(float* p, R v) { _mm256_storeu_ps(p, v); }
  static void store(half_t* p, R v) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm256_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
  }
  static void store(M m, float* p, R v) { _mm256_maskstore_ps(p, m, v); }
  static void store(M m, half_t* p, R v) {
    alignas(32) int32_t mk[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(mk), m);
    alignas(16) half_t t[8];
    _mm_store_si128(reinterpret_cast<__m128i*>(t), _mm256_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
    for (int i = 0; i < 8; ++i)
      if (mk[i]) p[i] = t[i];
  }
  static M range(int lo, int hi) {
    const __m256i i = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    return _mm256_and_si256(_mm256_cmpgt_epi32(i, _mm256_set1_epi32(lo - 1)), _mm256_cmpgt_epi32(_mm256_set1_epi32(hi), i));
  }
  static M first(int n) { return range(0, n); }
  static R add(R a, R b) { return _mm256_add_ps(a, b); }
  static R sub(R a, R b) { return _mm256_sub_ps(a, b); }
  static R mul(R a, R b) { return _mm256_mul_ps(a, b); }
  static R div(R a, R b) { return _mm256_div_ps(a, b); }
  static R fma(R a, R b, R c) { return _mm256_fmadd_ps(a, b, c); }
  static R fnma(R a, R b, R c) { return _mm256_fnmadd_ps(a, b, c); }
  static R max(R a, R b) { return _mm256_max_ps(a, b); }
  static R min(R a, R b) { return _mm256_min_ps(a, b); }
  static R sqrt(R a) { return _mm256_sqrt_ps(a); }
  static R abs(R a) { return _mm256_andnot_ps(_mm256_set1_ps(-0.f), a); }
  static R round(R a) { return _mm256_round_ps(a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
  static R pow2i(R n) {
    return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23));
  }
  static R copysign(R mag, R sgn) {
    const R m = _mm256_set1_ps(-0.f);
    return _mm256_or_ps(_mm256_andnot_ps(m, mag), _mm256_and_ps(m, sgn));
  }
  static float sum(R a) {
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
  }
  static float hmax(R a) {
    __m128 s = _mm_max_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps(a, 1));
    s = _mm_max_ps(s, _mm_movehl_ps(s, s));
    s = _mm_max_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
  }
  // Even-indexed elements of p[0 .. 16) (stride-2 loads); m selects the lanes, which are all that is
  // read. All lanes: two loads, p[0 .. 8) and p[7 .. 15) (its odd lanes are p[8], ..., p[14]), one
  // in-lane shuffle and a cross-lane permute. Some lanes: a masked gather (FP32), element by element
  // (FP16; borders only).
  static R even_odd(__m256 a, __m256 b) {  // a0 a2 a4 a6 b1 b3 b5 b7
    const __m256 s = _mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 2, 0));  // a0 a2 b1 b3 | a4 a6 b5 b7
    return _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(s), _MM_SHUFFLE(3, 1, 2, 0)));
  }
  static R load_s2(M m, const float* p) {
    if (_mm256_movemask_ps(_mm256_castsi256_ps(m)) == 0xFF) return even_odd(_mm256_loadu_ps(p), _mm256_loadu_ps(p + 7));
    return _mm256_mask_i32gather_ps(_mm256_setzero_ps(), p, _mm256_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14), _mm256_castsi256_ps(m), 4);
  }
  static R load_s2(M m, const half_t* p) {
    if (_mm256_movemask_ps(_mm256_castsi256_ps(m)) == 0xFF)
      return even_odd(_mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))),
                      _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 7))));
    alignas(32) int32_t mk[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(mk), m);
    alignas(32) float t[8];
    for (int i = 0; i < 8; ++i) t[i] = mk[i] ? to_f(p[2 * i]) : 0.f;
    return _mm256_load_ps(t);
  }
  // Even-indexed elements of p[0 .. 16), all of which may be read.
  template <typename T>
  static R load_s2_all(const T* p) { return load_s2(first(W), p); }
  // p[0], p[4], ..., p[28] (reads p[0 .. 32)).
  static R load_s4(const float* p) { return _mm256_i32gather_ps(p, _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28), 4); }
  static void deinterleave(R a, R b, R& e, R& o) {  // e = a0 a2 a4 a6 b0 b2 b4 b6, o = the odd ones
    e = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0x88)), 0xD8));
    o = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0xDD)), 0xD8));
  }
  template <int S>
  static R shift_lanes(R lo, R hi) {  // lanes S .. 7 of lo, then 0 .. S-1 of hi (0 <= S < 8)
    static_assert(S >= 0 && S < 8);
    if constexpr (S == 0) return lo;
    else if constexpr (S >= 4)  // (lo.high, hi.low) then (hi.high, ...), S - 4 lanes on
      return shift_lanes<S - 4>(_mm256_permute2f128_ps(lo, hi, 0x21), _mm256_permute2f128_ps(hi, hi, 0x01));
    else {
      const __m256i l = _mm256_castps_si256(lo), t = _mm256_castps_si256(_mm256_permute2f128_ps(lo, hi, 0x21));
      return _mm256_castsi256_ps(_mm256_alignr_epi8(t, l, 4 * S));
    }
  }
  static void load_s4x6(const float* p, R (&o)[6]) {  // o[j] = p[j], p[4 + j], ... for j < 6 (reads p[0 .. 34))
    for (int j = 0; j < 6; ++j) o[j] = load_s4(p + j);
  }
  static void store_interleave(float* p, R e, R o) {  // p[0 .. 2W) = e0 o0 e1 o1 ...
    const __m256 l = _mm256_unpacklo_ps(e, o), h = _mm256_unpackhi_ps(e, o);  // e0 o0 e1 o1 | e4 o4 e5 o5, e2 o2 e3 o3 | ...
    _mm256_storeu_ps(p, _mm256_permute2f128_ps(l, h, 0x20));
    _mm256_storeu_ps(p + 8, _mm256_permute2f128_ps(l, h, 0x31));
  }
  static float to_f(float x) { return x; }
  static float to_f(half_t x) { return _cvtsh_ss(x); }
};
#else
struct V {
  using R = float;
  using M = bool;
  static constexpr int W = 1;
  static R zero() { return 0.f; }
  static R set1(float f) { return f; }
  static R load(const float* p) { return *p; }
  static R load(const half_t* p) { return vilrt::plan::half_to_float(*p); }
  static R load(M m, const float* p) { return m ? *p : 0.f; }
  static R load(M m, const half_t* p) { return m ? vilrt::plan::half_to_float(*p) : 0.f; }
  static void store(float* p, R v) { *p = v; }
  static void store(half_t* p, R v) { *p = vilrt::plan::float_to_half(v); }
  static void store(M m, float* p, R v) { if (m) *p = v; }
  static void store(M m, half_t* p, R v) { if (m) *p = vilrt::plan::float_to_half(v); }
  static M first(int n) { return n > 0; }
  static M range(int lo, int hi) { return lo <= 0 && 0 < hi; }
  static R add(R a, R b) { return a + b; }
  static R sub(R a, R b) { return a - b; }
  static R mul(R a, R b) { return a * b; }
  static R div(R a, R b) { return a / b; }
  static R fma(R a, R b, R c) { return a * b + c; }
  static R fnma(R a, R b, R c) { return c - a * b; }
  static R max(R a, R b) { return a > b ? a : b; }
  static R min(R a, R b) { return a < b ? a : b; }
  static R sqrt(R a) { return std::sqrt(a); }
  static R abs(R a) { return std::fabs(a); }
  static R round(R a) { return std::nearbyint(a); }
  static R pow2i(R n) { return std::ldexp(1.f, int(n)); }
  static R copysign(R mag, R sgn) { return std::copysign(mag, sgn); }
  static float sum(R a) { return a; }
  static float hmax(R a) { return a; }
  template <typename T>
  static R load_s2(M m, const T* p) { return load(m, p); }
  template <typename T>
  static R load_s2_all(const T* p) { return load(p); }
  static R load_s4(const float* p) { return *p; }
  static void load_s4x6(const float* p, R (&o)[6]) {
    for (int j = 0; j < 6; ++j) o[j] = p[j];
  }
  static void deinterleave(R a, R b, R& e, R& o) {  // one lane: a is the even element, b the odd
    e = a;
    o = b;
  }
  template <int S>
  static R shift_lanes(R lo, R hi) {  // S lanes on: S = 0 keeps lo, S = 1 is hi (kernels use S < W)
    static_assert(S == 0 || S == 1);
    return S == 0 ? lo : hi;
  }
  static void store_interleave(float* p, R e, R o) { p[0] = e; p[1] = o; }
};
#endif

// ---- scalar binary16 conversion (F16C where the level has it) ----
#if defined(VILRT_CPU_ISA_AVX512) || defined(VILRT_CPU_ISA_AVX2)
inline float h2f(half_t h) { return _cvtsh_ss(h); }
inline half_t f2h(float f) { return half_t(_cvtss_sh(f, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)); }
#elif !defined(VILRT_CPU_ISA_NEON)  // NEON: h2f / f2h in simd_neon.h
inline float h2f(half_t h) { return vilrt::plan::half_to_float(h); }
inline half_t f2h(float f) { return vilrt::plan::float_to_half(f); }
#endif

// ---- math on vectors (shared by every level) ----

// exp(x), relative error ~2e-7 over the float range (Cephes polynomial after range reduction).
inline V::R vexp(V::R x) {
  x = V::min(V::set1(88.3f), V::max(V::set1(-87.3f), x));  // x second: NaN stays NaN (see max / min)
  const V::R fx = V::round(V::mul(x, V::set1(1.44269504088896341f)));
  x = V::fnma(fx, V::set1(0.693359375f), x);
  x = V::fnma(fx, V::set1(-2.12194440e-4f), x);
  V::R y = V::set1(1.9875691500e-4f);
  y = V::fma(y, x, V::set1(1.3981999507e-3f));
  y = V::fma(y, x, V::set1(8.3334519073e-3f));
  y = V::fma(y, x, V::set1(4.1665795894e-2f));
  y = V::fma(y, x, V::set1(1.6666665459e-1f));
  y = V::fma(y, x, V::set1(5.0000001201e-1f));
  y = V::fma(y, V::mul(x, x), V::add(x, V::set1(1.f)));
  return V::mul(y, V::pow2i(fx));
}

// erf(x), absolute error <= 1.5e-7 (Abramowitz & Stegun 7.1.26).
inline V::R verf(V::R x) {
  const V::R ax = V::abs(x);
  const V::R t = V::div(V::set1(1.f), V::fma(V::set1(0.3275911f), ax, V::set1(1.f)));
  V::R y = V::set1(1.061405429f);
  y = V::fma(y, t, V::set1(-1.453152027f));
  y = V::fma(y, t, V::set1(1.421413741f));
  y = V::fma(y, t, V::set1(-0.284496736f));
  y = V::fma(y, t, V::set1(0.254829592f));
  y = V::mul(y, t);
  const V::R e = vexp(V::mul(V::sub(V::zero(), ax), ax));
  return V::copysign(V::fnma(y, e, V::set1(1.f)), x);
}

inline V::R vsigmoid(V::R x) { return V::div(V::set1(1.f), V::add(V::set1(1.f), vexp(V::sub(V::zero(), x)))); }

inline V::R vtanh(V::R x) {  // 2 sigmoid(2x) - 1
  return V::sub(V::mul(V::set1(2.f), vsigmoid(V::add(x, x))), V::set1(1.f));
}

}  // namespace
