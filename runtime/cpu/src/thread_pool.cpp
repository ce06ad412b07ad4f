#include "vilrt/cpu/thread_pool.h"

#include <algorithm>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define VILRT_PAUSE() _mm_pause()
#else
#define VILRT_PAUSE() ((void)0)
#endif

namespace vilrt::cpu {

namespace {
constexpr int kSpin = 4000;  // a few tens of microseconds of spinning before sleeping
}

ThreadPool::ThreadPool(int threads) : nthreads_(threads < 1 ? 1 : threads) {
  for (int t = 1; t < nthreads_; ++t) workers_.emplace_back([this, t] { worker(t); });
}

ThreadPool::~ThreadPool() {
  stop_.store(true);
  generation_.fetch_add(1);
  generation_.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadPool::participate(uint32_t job, int tid) {
  Job& j = jobs_[job & 1];
  for (;;) {
    uint64_t s = state_.load(std::memory_order_acquire);
    if (uint32_t(s >> 32) != job) return;
    const int64_t idx = int64_t(s & 0xFFFFFFFFu);
    if (idx >= j.nchunks) return;
    if (!state_.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel)) continue;
    const int64_t b = idx * j.chunk, e = std::min(j.n, b + j.chunk);
    try {
      j.fn(j.ctx, b, e, tid);
    } catch (...) {
      bool expected = false;
      if (has_error_.compare_exchange_strong(expected, true)) error_ = std::current_exception();
    }
    j.done.fetch_add(1, std::memory_order_acq_rel);
  }
}

void ThreadPool::worker(int tid) {
  uint32_t seen = 0;
  for (;;) {
    uint32_t g = generation_.load(std::memory_order_acquire);
    for (int i = 0; g == seen && i < kSpin; ++i) {
      VILRT_PAUSE();
      g = generation_.load(std::memory_order_acquire);
    }
    while (g == seen) {
      generation_.wait(seen, std::memory_order_acquire);
      g = generation_.load(std::memory_order_acquire);
    }
    seen = g;
    if (stop_.load()) return;
    participate(g, tid);
  }
}

void ThreadPool::run(int64_t n, int64_t chunk, Fn fn, void* ctx) {
  const uint32_t job = generation_.load(std::memory_order_relaxed) + 1;
  Job& j = jobs_[job & 1];
  j.fn = fn;
  j.ctx = ctx;
  j.n = n;
  j.chunk = chunk;
  j.nchunks = (n + chunk - 1) / chunk;
  j.done.store(0, std::memory_order_relaxed);
  has_error_.store(false);
  state_.store(uint64_t(job) << 32, std::memory_order_release);
  generation_.store(job, std::memory_order_release);
  generation_.notify_all();
  participate(job, 0);
  while (j.done.load(std::memory_order_acquire) != j.nchunks) VILRT_PAUSE();
  if (has_error_.load()) std::rethrow_exception(error_);
}

}  // namespace vilrt::cpu
