// The FMA peak behind "% of peak": an FMA-bound loop at the best ISA level on `threads` threads.
// The ISA loops live in their own translation units (peak_avx2.cpp, peak_avx512.cpp for x86-64,
// peak_neon.cpp for aarch64); elsewhere no peak is measured (0).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "vilrt/cpu/isa.h"
#include "vilrt/harness/bench.h"

namespace vilrt::bench {

#if defined(__x86_64__)
namespace detail {
float fma_loop_avx512(int64_t iters);
float fma_loop_avx2(int64_t iters);
}  // namespace detail

double measure_fma_peak(int threads) {
  using Clock = std::chrono::steady_clock;
  const bool a512 = cpu::isa_supported(rt::CpuIsa::Avx512), a2 = cpu::isa_supported(rt::CpuIsa::Avx2);
  if (!a512 && !a2) return 0;
  const int lanes = a512 ? 16 : 8, chains = a512 ? 16 : 12;  // as in peak_avx512.cpp / peak_avx2.cpp
  auto loop = [&](int64_t it) { return a512 ? detail::fma_loop_avx512(it) : detail::fma_loop_avx2(it); };
  // Many short samples, the best kept: on a shared machine some sample runs undisturbed. Every
  // participant (the caller too) warms its core and waits at a barrier; the wall time runs from the
  // caller leaving the barrier to the last join, so thread creation stays outside it.
  const int64_t iters = a512 ? 1000000 : 2000000;
  double best = 0;
  for (int rep = 0; rep < 15; ++rep) {
    std::atomic<int> ready{0};
    std::atomic<float> sink{0.f};
    Clock::time_point t0;
    auto body = [&](bool caller) {
      sink.store(sink.load() + loop(iters / 8));  // warm up clocks
      ready.fetch_add(1);
      while (ready.load() < threads) {
      }
      if (caller) t0 = Clock::now();
      sink.store(sink.load() + loop(iters));
    };
    std::vector<std::thread> ts;
    for (int t = 1; t < threads; ++t) ts.emplace_back(body, false);
    body(true);
    for (auto& t : ts) t.join();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    best = std::max(best, double(threads) * double(iters) * chains * lanes * 2.0 / s / 1e9);
  }
  return best;
}
#elif defined(__aarch64__)
namespace detail {
float fma_loop_neon(int64_t iters);
}  // namespace detail

double measure_fma_peak(int threads) {
  using Clock = std::chrono::steady_clock;
  if (!cpu::isa_supported(rt::CpuIsa::Neon)) return 0;
  constexpr int lanes = 4, chains = 16;
  detail::fma_loop_neon(100000);  // warm up clocks
  const int64_t iters = 4000000;
  double best = 0;
  for (int rep = 0; rep < 3; ++rep) {
    std::vector<std::thread> ts;
    volatile float sink = 0;
    const auto t0 = Clock::now();
    for (int t = 1; t < threads; ++t) ts.emplace_back([&] { sink = sink + detail::fma_loop_neon(iters); });
    sink = sink + detail::fma_loop_neon(iters);
    for (auto& t : ts) t.join();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    best = std::max(best, double(threads) * double(iters) * chains * lanes * 2.0 / s / 1e9);
  }
  return best;
}
#else
double measure_fma_peak(int) { return 0; }
#endif

}  // namespace vilrt::bench
