// vilrt/cpu/thread_pool.h — a fixed pool of worker threads for the CPU backend's kernels.
//
// parallel_for(n, f) cuts [0, n) into contiguous chunks that the caller and the workers claim
// dynamically (an atomic counter), calling f(begin, end, participant) per chunk; participant 0 is the
// calling thread, workers are 1..threads-1 (use it to index per-thread scratch). Dynamic claiming
// keeps a descheduled worker from stalling a kernel on a busy machine: whatever it has not claimed,
// the caller runs. `work` (approximate element operations) lets tiny jobs run inline.
// Every wait is bounded: workers between jobs, and the caller for the chunks still running on
// workers, spin briefly, then yield, then sleep (workers on the job counter's futex, the caller on
// a condition variable that the worker finishing the last chunk signals). A job's parameters are
// read only by a participant that has claimed one of its chunks (an acquire RMW on the state word
// the caller published with release), so the pool needs no stronger ordering than C++'s: it is the
// same on x86-64 and aarch64. No allocation per call.
// Ownership: owns its threads; the destructor joins them. Thread-safety: one caller at a time (a
// pool belongs to one ExecutionContext). Failure: an exception thrown by f is captured and rethrown
// on the caller after every claimed chunk has finished.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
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
  // Written by the caller before it publishes the job; read by a participant only after it has
  // claimed a chunk, and never again after its last `done` increment.
  struct Job {
    Fn fn = nullptr;
    void* ctx = nullptr;
    int64_t n = 0, chunk = 1, nchunks = 0;
    alignas(64) std::atomic<int64_t> done{0};
  };
  void worker(int tid);
  void participate(uint32_t job, int tid);
  void wait_done(const Job& j);

  int nthreads_;
  std::vector<std::thread> workers_;
  Job jobs_[2];  // alternating slots: a late worker of job j never sees job j+1's parameters
  alignas(64) std::atomic<uint64_t> state_{0};  // (job id << 32) | chunks not yet claimed
  alignas(64) std::atomic<uint32_t> generation_{0};
  // The caller's sleep once spinning and yielding have not seen its job finish.
  std::atomic<bool> caller_sleeping_{false};
  std::mutex mu_;
  std::condition_variable done_cv_;
  std::atomic<bool> stop_{false};
  std::exception_ptr error_;
  std::atomic<bool> has_error_{false};
};

}  // namespace vilrt::cpu
