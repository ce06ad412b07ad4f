#include "vilrt/cpu/thread_pool.h"

#include <algorithm>

#include "spin_pause.h"

namespace vilrt::cpu {

namespace {
constexpr int kSpin = 4000;  // a few tens of microseconds of spinning before yielding
constexpr int kYield = 64;   // then this many sched_yield()s (a busy host runs the others) before sleeping
constexpr int64_t kMaxChunks = 0xFFFFFFFF;  // the state word's low half counts unclaimed chunks
}  // namespace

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
    const uint32_t left = uint32_t(s);
    if (left == 0) return;
    if (!state_.compare_exchange_weak(s, s - 1, std::memory_order_acq_rel, std::memory_order_acquire)) continue;
    // Claimed: this RMW read the caller's release store of the job (or a later claim of it), so
    // j's parameters are the job's, and the caller rewrites them only after `done` is complete.
    const int64_t nchunks = j.nchunks;
    const int64_t idx = nchunks - int64_t(left);
    const int64_t b = idx * j.chunk, e = std::min(j.n, b + j.chunk);
    try {
      j.fn(j.ctx, b, e, tid);
    } catch (...) {
      bool expected = false;
      if (has_error_.compare_exchange_strong(expected, true)) error_ = std::current_exception();
    }
    // seq_cst with the load of caller_sleeping_: either the caller's check of `done` sees this
    // increment, or this thread sees the caller asleep and wakes it.
    const bool last = j.done.fetch_add(1, std::memory_order_seq_cst) + 1 == nchunks;
    if (last && tid != 0 && caller_sleeping_.load(std::memory_order_seq_cst)) {
      { std::lock_guard<std::mutex> lock(mu_); }  // the caller is in wait() or has not yet checked
      done_cv_.notify_one();
    }
  }
}

void ThreadPool::worker(int tid) {
  uint32_t seen = 0;
  for (;;) {
    uint32_t g = generation_.load(std::memory_order_acquire);
    for (int i = 0; g == seen && i < kSpin + kYield; ++i) {
      if (i < kSpin) spin_pause(); else std::this_thread::yield();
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

void ThreadPool::wait_done(const Job& j) {
  auto finished = [&] { return j.done.load(std::memory_order_seq_cst) == j.nchunks; };
  for (int i = 0; i < kSpin + kYield; ++i) {
    if (finished()) return;
    if (i < kSpin) spin_pause(); else std::this_thread::yield();
  }
  caller_sleeping_.store(true, std::memory_order_seq_cst);
  {
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, finished);
  }
  caller_sleeping_.store(false, std::memory_order_relaxed);
}

void ThreadPool::run(int64_t n, int64_t chunk, Fn fn, void* ctx) {
  if (n <= 0) return;
  chunk = std::max<int64_t>(chunk, 1);
  if ((n - 1) / chunk + 1 > kMaxChunks) chunk = (n - 1) / kMaxChunks + 1;
  const uint32_t job = generation_.load(std::memory_order_relaxed) + 1;
  Job& j = jobs_[job & 1];
  j.fn = fn;
  j.ctx = ctx;
  j.n = n;
  j.chunk = chunk;
  j.nchunks = (n - 1) / chunk + 1;
  j.done.store(0, std::memory_order_relaxed);
  has_error_.store(false, std::memory_order_relaxed);
  state_.store(uint64_t(job) << 32 | uint64_t(j.nchunks), std::memory_order_release);
  // seq_cst: ordered before notify_all's check for sleeping workers.
  generation_.store(job, std::memory_order_seq_cst);
  generation_.notify_all();
  participate(job, 0);
  wait_done(j);
  if (has_error_.load(std::memory_order_relaxed)) std::rethrow_exception(error_);
}

}  // namespace vilrt::cpu
