// vilrt/cpu/thread_pool.h — a fixed pool of worker threads for the CPU backend's kernels.
//
// parallel_for(n, f) cuts [0, n) into contiguous chunks that the caller and the workers claim
// dynamically (an atomic counter), calling f(begin, end, participant) per chunk; participant 0 is the
// calling thread, workers are 1..threads-1 (use it to index per-thread scratch). Dynamic claiming
// keeps a descheduled worker from stalling a kernel on a busy machine: whatever it has not claimed,
// the caller runs. `work` (approximate element operations) lets tiny jobs run inline.
// Workers spin briefly between jobs, then sleep (futex wait). No allocation per call.
// Ownership: owns its threads; the destructor joins them. Thread-safety: one caller at a time (a
// pool belongs to one ExecutionContext). Failure: an exception thrown by f is captured and rethrown
// on the caller after every claimed chunk has finished.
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

  using Fn = void (*)(void* ctx, int64_t begin, int64_t end, int participant);
  // Runs chunks of `chunk` items of [0, n).
  void run(int64_t n, int64_t chunk, Fn fn, void* ctx);

  // Jobs below this many element operations run on the caller alone.
  static constexpr int64_t kInlineWork = 1 << 15;

  template <typename F>
  void parallel_for(int64_t n, F&& f, int64_t work = INT64_MAX) {
    if (n <= 0) return;
    if (nthreads_ == 1 || n == 1 || work < kInlineWork) { f(int64_t(0), n, 0); return; }
    const int64_t chunk = std::max<int64_t>(1, n / (int64_t(nthreads_) * 4));
    run(n, chunk, [](void* c, int64_t b, int64_t e, int t) { (*static_cast<F*>(c))(b, e, t); }, &f);
  }

 private:
  struct Job {
    Fn fn = nullptr;
    void* ctx = nullptr;
    int64_t n = 0, chunk = 1, nchunks = 0;
    alignas(64) std::atomic<int64_t> done{0};
  };
  void worker(int tid);
  void participate(uint32_t job, int tid);

  int nthreads_;
  std::vector<std::thread> workers_;
  Job jobs_[2];  // alternating slots: a late worker of job j never sees job j+1's parameters
  alignas(64) std::atomic<uint64_t> state_{0};  // (job id << 32) | next chunk
  alignas(64) std::atomic<uint32_t> generation_{0};
  std::atomic<bool> stop_{false};
  std::exception_ptr error_;
  std::atomic<bool> has_error_{false};
};

}  // namespace vilrt::cpu
