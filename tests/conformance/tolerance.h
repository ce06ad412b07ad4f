// tests/conformance/tolerance.h — the one tolerance per precision regime of the conformance harness,
// and the error measure they bound. Every backend run of every case is compared with the reference
// executor on the source graph (FP32 math, double sums) by the normwise relative error
//   max_i |got_i - ref_i| / max(max_i |ref_i|, 1e-6)        (a NaN or a shape mismatch: infinity).
// Header-only, no state.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "vilrt/tensor.h"

namespace vilrt::conformance {

enum class Regime {
  Fp32,         // FP32 storage and arithmetic
  Fp16Storage,  // inputs, weights, intermediates and outputs stored as binary16, FP32 arithmetic
  Fp16Arith,    // binary16 storage and arithmetic (Vulkan f16a variant)
  Bf16Dot,      // CPU: conv inputs and weights rounded to bfloat16, FP32 sums (EngineOptions::cpu.bf16)
};

// FP32: reordered sums only. FP16 storage: binary16 keeps 11 bits (4.9e-4 relative per rounding); a
// few roundings plus the K-term sums of convs stay well inside 1e-2. FP16 arithmetic adds the
// rounding of every partial result. BF16 keeps 8 bits (3.9e-3 relative per rounding).
inline double tolerance(Regime r) {
  switch (r) {
    case Regime::Fp32: return 1e-4;
    case Regime::Fp16Storage: return 1e-2;
    case Regime::Fp16Arith: return 2e-2;
    case Regime::Bf16Dot: return 3e-2;
  }
  return 0;
}

inline const char* regime_name(Regime r) {
  switch (r) {
    case Regime::Fp32: return "fp32";
    case Regime::Fp16Storage: return "fp16";
    case Regime::Fp16Arith: return "fp16arith";
    case Regime::Bf16Dot: return "bf16dot";
  }
  return "?";
}

// The normwise relative error above; *worst receives the index of the largest difference.
inline double rel_error(const float* got, size_t n, const Tensor& ref, size_t* worst = nullptr) {
  if (n != ref.data.size()) return std::numeric_limits<double>::infinity();
  double num = 0, den = 1e-6;
  for (size_t i = 0; i < n; ++i) {
    const double d = std::fabs(double(got[i]) - double(ref.data[i]));
    if (std::isnan(d)) {
      if (worst) *worst = i;
      return std::numeric_limits<double>::infinity();
    }
    if (d > num) {
      num = d;
      if (worst) *worst = i;
    }
    den = std::max(den, std::fabs(double(ref.data[i])));
  }
  return num / den;
}

}  // namespace vilrt::conformance
