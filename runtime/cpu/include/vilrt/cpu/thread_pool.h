// vilrt/cpu/thread_pool.h — a fixed pool of worker threads for the CPU backend's kernels.
//
// parallel_for(n, f) splits [0, n) into `threads()` contiguous ranges (static partition, so a
// kernel's work-to-thread mapping is deterministic) and calls f(begin, end, thread_index) on each;
// the calling thread runs range 0. Workers spin briefly between jobs, then sleep (futex wait).
// No allocation per call: the job is a function pointer and a context pointer.
// Ownership: owns its threads; the destructor joins them. Thread-safety: one caller at a time (a
// pool belongs to one ExecutionContext). Failure: an exception thrown by f on a worker is captured
// and rethrown on the caller after all ranges finish.
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <thread>
#include <vector>

namespace vilrt::cpu {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return nthreads_; }

  using Fn = void (*)(void* ctx, int64_t begin, int64_t end, int tid);
  void run(int64_t n, Fn fn, void* ctx);

  template <typename F>
  void parallel_for(int64_t n, F&& f) {
    if (n <= 0) return;
    if (nthreads_ == 1 || n == 1) { f(int64_t(0), n, 0); return; }
    run(n, [](void* c, int64_t b, int64_t e, int t) { (*static_cast<F*>(c))(b, e, t); }, &f);
  }

 private:
  void worker(int tid);
  void run_range(int tid);

  int nthreads_;
  std::vector<std::thread> workers_;
  alignas(64) std::atomic<uint64_t> generation_{0};
  alignas(64) std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
  int64_t n_ = 0;
  std::exception_ptr error_;
  std::atomic<bool> has_error_{false};
};

}  // namespace vilrt::cpu
