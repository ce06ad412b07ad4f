// An independent check of the FMA peak (bench/cpu/fma_peak.cpp): hand-written inline assembly, a
// different loop and timing from measure_fma_peak (runtime/harness/src/peak.cpp), so that a compiler
// that spills the harness loop's accumulators shows as a disagreement. `vilrt bench --peak` prints
// both. Thread-safe (no shared state); returns 0 where no x86-64 AVX2/AVX-512 level is present.
#pragma once

namespace vilrt::bench::check {

struct FmaCheck {
  double gflops = 0;       // best of the repeats, all threads together
  const char* isa = "";    // "avx512" (14 zmm accumulators) | "avx2" (12 ymm) | "" (not measured)
};

FmaCheck fma_peak_asm(int threads);

}  // namespace vilrt::bench::check
