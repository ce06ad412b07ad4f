// Shared by every kernel family: element access (FP32 / FP16 storage), activations and the conv
// epilogue. Included by the family headers; compiled per ISA with them.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include "../simd.h"
#include "vilrt/cpu/kernels.h"

namespace {

// Work items of a conv: base_items (batch x groups x tiles) times the output-channel-block chunks
// that cblocks is split into, only as far as `target` items overall needs (each split redoes the
// tile's input packing or transform). Returns {chunks, blocks per chunk}.
struct ChunkSplit {
  int64_t chunks, per_chunk;
};
inline ChunkSplit split_cblocks(int64_t cblocks, int64_t base_items, int64_t target) {
  int64_t chunks = 1;
  if (base_items < target) chunks = std::min<int64_t>(cblocks, (target + base_items - 1) / base_items);
  const int64_t per_chunk = (cblocks + chunks - 1) / chunks;
  return {(cblocks + per_chunk - 1) / per_chunk, per_chunk};
}

// Per-vector helpers of the kernels' inner loops and epilogues: inlined even where GCC's size
// heuristics would call them (a call per output vector, its activation switch re-dispatched).
#define VILRT_HOT_INLINE __attribute__((always_inline)) inline

// f(std::integral_constant<int, I>{}) for I = 0 .. N-1, unrolled (compile-time lane shifts).
template <class F, int... I>
VILRT_HOT_INLINE void static_for_impl(F&& f, std::integer_sequence<int, I...>) {
  (f(std::integral_constant<int, I>{}), ...);
}
template <int N, class F>
VILRT_HOT_INLINE void static_for(F&& f) {
  static_for_impl(f, std::make_integer_sequence<int, N>{});
}
#define VILRT_HOT_INLINE_LAMBDA __attribute__((always_inline))  // after a lambda's parameter list

using namespace vilrt::cpu;
using vilrt::plan::Activation;
using vilrt::plan::DType;
using R = V::R;
using M = V::M;
constexpr int VW = V::W;

// ------------------------------------------------------------------ element access

inline R ld(DType dt, const void* p, int64_t off) {
  return dt == DType::F32 ? V::load(static_cast<const float*>(p) + off) : V::load(static_cast<const half_t*>(p) + off);
}
inline R ld(DType dt, M m, const void* p, int64_t off) {
  return dt == DType::F32 ? V::load(m, static_cast<const float*>(p) + off) : V::load(m, static_cast<const half_t*>(p) + off);
}
inline void st(DType dt, void* p, int64_t off, R v) {
  if (dt == DType::F32) V::store(static_cast<float*>(p) + off, v);
  else V::store(static_cast<half_t*>(p) + off, v);
}
inline void st(DType dt, M m, void* p, int64_t off, R v) {
  if (dt == DType::F32) V::store(m, static_cast<float*>(p) + off, v);
  else V::store(m, static_cast<half_t*>(p) + off, v);
}
inline float ld1(DType dt, const void* p, int64_t off) {
  return dt == DType::F32 ? static_cast<const float*>(p)[off] : h2f(static_cast<const half_t*>(p)[off]);
}
inline void st1(DType dt, void* p, int64_t off, float v) {
  if (dt == DType::F32) static_cast<float*>(p)[off] = v;
  else static_cast<half_t*>(p)[off] = f2h(v);
}
inline float ldt(const float* p) { return *p; }
inline float ldt(const half_t* p) { return h2f(*p); }

// VW elements of an image row (w wide) from column c0, zero outside [0, w): the row copies of the
// GEMM convs' windows, the Winograd input gather and the depthwise narrow-plane buffer.
template <typename TX>
VILRT_HOT_INLINE R load_row_padded(const TX* row, int64_t c0, int64_t w) {
  const int lo = int(std::clamp<int64_t>(-c0, 0, VW)), hi = int(std::clamp<int64_t>(w - c0, 0, VW));
  return lo >= hi ? V::zero() : (lo == 0 && hi == VW ? V::load(row + c0) : V::load(V::range(lo, hi), row + c0));
}

// ------------------------------------------------------------------ activations

// NaN propagates through every activation (IEEE / PyTorch semantics): V::max / V::min return their
// second operand when either is NaN (as _mm*_max_ps / _mm*_min_ps do), so the value that may be NaN
// is always passed second. Same instruction count as the other order.
VILRT_HOT_INLINE R act_apply(R v, const Act& a) {
  switch (a.kind) {
    case Activation::None: return v;
    case Activation::Relu: return V::max(V::zero(), v);
    case Activation::HardSwish:
      return V::mul(v, V::min(V::set1(1.f), V::max(V::zero(), V::fma(v, V::set1(1.f / 6.f), V::set1(0.5f)))));
    case Activation::HardSigmoid:
      return V::min(V::set1(1.f), V::max(V::zero(), V::fma(v, V::set1(a.alpha), V::set1(a.beta))));
    case Activation::Sigmoid: return vsigmoid(v);
    case Activation::SiLU: return V::mul(v, vsigmoid(v));
    case Activation::Gelu:
      return V::mul(V::mul(V::set1(0.5f), v), V::add(V::set1(1.f), verf(V::mul(v, V::set1(0.70710678118654752f)))));
    case Activation::GeluTanh: {
      const R u = V::mul(V::set1(0.7978845608028654f), V::fma(V::mul(V::set1(0.044715f), v), V::mul(v, v), v));
      return V::mul(V::mul(V::set1(0.5f), v), V::add(V::set1(1.f), vtanh(u)));
    }
  }
  return v;
}

// Calls fn(f) with f(v) = the activation: a compile-time function for the common kinds, so that a
// store loop written once runs without the activation's switch per vector (checked once per call).
template <typename Fn>
VILRT_HOT_INLINE void with_act(const Act& a, Fn&& fn) {
  switch (a.kind) {
    case Activation::None: return fn([](R v) VILRT_HOT_INLINE_LAMBDA { return v; });
    case Activation::Relu: return fn([](R v) VILRT_HOT_INLINE_LAMBDA { return V::max(V::zero(), v); });
    case Activation::HardSwish: return fn([](R v) VILRT_HOT_INLINE_LAMBDA { return act_apply(v, Act{Activation::HardSwish}); });
    default: return fn([&a](R v) VILRT_HOT_INLINE_LAMBDA { return act_apply(v, a); });
  }
}

// Epilogue of conv kernels at element offset `off` of the output planes (same for res / blend).
struct Epi {
  const ConvArgs* a;
  bool res, blend;
  VILRT_HOT_INLINE R apply(R v, int64_t off_y, int64_t off_r, int64_t off_a, int64_t off_b, M m, bool full) const {
    if (blend) {
      const R ga = full ? ld(a->blend_a.dt, a->blend_a.p, off_a) : ld(a->blend_a.dt, m, a->blend_a.p, off_a);
      const R gb = full ? ld(a->blend_b.dt, a->blend_b.p, off_b) : ld(a->blend_b.dt, m, a->blend_b.p, off_b);
      v = V::fma(v, V::sub(ga, gb), gb);
    }
    if (res) v = V::add(v, full ? ld(a->res.dt, a->res.p, off_r) : ld(a->res.dt, m, a->res.p, off_r));
    (void)off_y;
    return v;
  }
};

}  // namespace
