#include "vilrt/cpu/thread_pool.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define VILRT_PAUSE() _mm_pause()
#else
#define VILRT_PAUSE() ((void)0)
#endif

namespace vilrt::cpu {

namespace {
constexpr int kSpin = 20000;  // ~50-100 us of spinning before sleeping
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

void ThreadPool::run_range(int tid) {
  const int64_t b = n_ * tid / nthreads_, e = n_ * (tid + 1) / nthreads_;
  if (b >= e) return;
  try {
    fn_(ctx_, b, e, tid);
  } catch (...) {
    bool expected = false;
    if (has_error_.compare_exchange_strong(expected, true)) error_ = std::current_exception();
  }
}

void ThreadPool::worker(int tid) {
  uint64_t seen = 0;
  for (;;) {
    uint64_t g = generation_.load(std::memory_order_acquire);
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
    run_range(tid);
    pending_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

void ThreadPool::run(int64_t n, Fn fn, void* ctx) {
  fn_ = fn;
  ctx_ = ctx;
  n_ = n;
  has_error_.store(false);
  pending_.store(nthreads_ - 1, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  run_range(0);
  while (pending_.load(std::memory_order_acquire) != 0) VILRT_PAUSE();
  if (has_error_.load()) std::rethrow_exception(error_);
}

}  // namespace vilrt::cpu
