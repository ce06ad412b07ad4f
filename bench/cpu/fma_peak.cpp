// The independent FMA-peak check (see include/vilrt/bench/fma_check.h): one inline-assembly block
// per ISA level holding the accumulators in named registers (zmm0-13 or ymm0-11; only registers 0-15,
// which a clobber list may name without -mavx512f), unrolled 8 times, timed from a start barrier as
// the span from the first thread's start to the last one's end. The
// assembler accepts these instructions without -mavx512f; they only run after the CPUID check.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "vilrt/bench/fma_check.h"
#include "vilrt/cpu/isa.h"

namespace vilrt::bench::check {

#if defined(__x86_64__)
namespace {

// trips x 8 x 14 vfmadd231ps zmm (16 lanes, 2 flops each).
void asm_avx512(uint64_t trips) {
  const float one = 1.0f, tiny = 1e-9f;
  asm volatile(
      "vbroadcastss %[one], %%zmm14\n\t"
      "vbroadcastss %[tiny], %%zmm15\n\t"
      "vxorps %%zmm0, %%zmm0, %%zmm0\n\t"
      "vmovaps %%zmm0, %%zmm1\n\t vmovaps %%zmm0, %%zmm2\n\t vmovaps %%zmm0, %%zmm3\n\t"
      "vmovaps %%zmm0, %%zmm4\n\t vmovaps %%zmm0, %%zmm5\n\t vmovaps %%zmm0, %%zmm6\n\t"
      "vmovaps %%zmm0, %%zmm7\n\t vmovaps %%zmm0, %%zmm8\n\t vmovaps %%zmm0, %%zmm9\n\t"
      "vmovaps %%zmm0, %%zmm10\n\t vmovaps %%zmm0, %%zmm11\n\t vmovaps %%zmm0, %%zmm12\n\t"
      "vmovaps %%zmm0, %%zmm13\n\t"
      "1:\n\t"
      ".rept 8\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm0\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm1\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm2\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm3\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm4\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm5\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm6\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm7\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm8\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm9\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm10\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm11\n\t"
      "vfmadd231ps %%zmm14, %%zmm15, %%zmm12\n\t vfmadd231ps %%zmm14, %%zmm15, %%zmm13\n\t"
      ".endr\n\t"
      "dec %[n]\n\t"
      "jnz 1b\n\t"
      "vzeroupper\n\t"
      : [n] "+r"(trips)
      : [one] "m"(one), [tiny] "m"(tiny)
      : "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10", "xmm11",
        "xmm12", "xmm13", "xmm14", "xmm15", "cc");
}

// trips x 8 x 12 vfmadd231ps ymm (8 lanes, 2 flops each).
void asm_avx2(uint64_t trips) {
  const float one = 1.0f, tiny = 1e-9f;
  asm volatile(
      "vbroadcastss %[one], %%ymm12\n\t"
      "vbroadcastss %[tiny], %%ymm13\n\t"
      "vxorps %%ymm0, %%ymm0, %%ymm0\n\t"
      "vmovaps %%ymm0, %%ymm1\n\t vmovaps %%ymm0, %%ymm2\n\t vmovaps %%ymm0, %%ymm3\n\t"
      "vmovaps %%ymm0, %%ymm4\n\t vmovaps %%ymm0, %%ymm5\n\t vmovaps %%ymm0, %%ymm6\n\t"
      "vmovaps %%ymm0, %%ymm7\n\t vmovaps %%ymm0, %%ymm8\n\t vmovaps %%ymm0, %%ymm9\n\t"
      "vmovaps %%ymm0, %%ymm10\n\t vmovaps %%ymm0, %%ymm11\n\t"
      "1:\n\t"
      ".rept 8\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm0\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm1\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm2\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm3\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm4\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm5\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm6\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm7\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm8\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm9\n\t"
      "vfmadd231ps %%ymm12, %%ymm13, %%ymm10\n\t vfmadd231ps %%ymm12, %%ymm13, %%ymm11\n\t"
      ".endr\n\t"
      "dec %[n]\n\t"
      "jnz 1b\n\t"
      "vzeroupper\n\t"
      : [n] "+r"(trips)
      : [one] "m"(one), [tiny] "m"(tiny)
      : "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10", "xmm11",
        "xmm12", "xmm13", "cc");
}

}  // namespace

FmaCheck fma_peak_asm(int threads) {
  using Clock = std::chrono::steady_clock;
  const bool a512 = cpu::isa_supported(rt::CpuIsa::Avx512), a2 = cpu::isa_supported(rt::CpuIsa::Avx2);
  if (!a512 && !a2) return {};
  if (threads < 1) threads = 1;
  const double flops_per_trip = a512 ? 8.0 * 14 * 16 * 2 : 8.0 * 12 * 8 * 2;
  const uint64_t trips = a512 ? 100000 : 200000;  // ~5 ms per sample; the best of 15 is kept
  auto body = [&](uint64_t n) { a512 ? asm_avx512(n) : asm_avx2(n); };
  FmaCheck r;
  r.isa = a512 ? "avx512" : "avx2";
  for (int rep = 0; rep < 15; ++rep) {
    std::atomic<int> ready{0};
    std::vector<Clock::time_point> t0(static_cast<size_t>(threads)), t1(static_cast<size_t>(threads));
    auto worker = [&](int t) {
      body(trips / 8);  // warm the clocks on this core
      ready.fetch_add(1);
      while (ready.load() < threads) {
      }
      t0[size_t(t)] = Clock::now();
      body(trips);
      t1[size_t(t)] = Clock::now();
    };
    std::vector<std::thread> ts;
    for (int t = 1; t < threads; ++t) ts.emplace_back(worker, t);
    worker(0);
    for (auto& t : ts) t.join();
    // The span from the first start to the last end: the threads must really have run side by side.
    const double span = std::chrono::duration<double>(*std::max_element(t1.begin(), t1.end()) -
                                                      *std::min_element(t0.begin(), t0.end())).count();
    if (span > 0) r.gflops = std::max(r.gflops, double(threads) * double(trips) * flops_per_trip / span / 1e9);
  }
  return r;
}
#else
FmaCheck fma_peak_asm(int) { return {}; }
#endif

}  // namespace vilrt::bench::check
