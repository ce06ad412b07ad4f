// The CPU backend's ThreadPool alone, under stress: thousands of tiny jobs (a few items each, so
// workers are mostly between jobs and every job is a handoff), 2-4 threads, every item covered
// exactly once and nothing outside [0, n); exceptions; a caller that has to sleep for a slow chunk;
// pools created and destroyed. Runs natively (tests/runtime) and under qemu-aarch64 in the lean
// build (tests/deploy). It checks results, never times.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "vilrt/cpu/thread_pool.h"

namespace {

using vilrt::cpu::ThreadPool;

constexpr int kJobs = 5000;
constexpr int64_t kMaxN = 97;

// Job `it` of a run: n in [1, kMaxN], chunk in [1, 8] (both vary from one job to the next, so a
// late worker that used the previous job's parameters would cover the wrong items).
int64_t job_n(int it) { return 1 + (int64_t(it) * 7919) % kMaxN; }
int64_t job_chunk(int it) { return 1 + (it * 31) % 8; }

class ThreadPoolStress : public ::testing::TestWithParam<int> {};

TEST_P(ThreadPoolStress, TinyJobsCoverEveryItemOnce) {
  const int threads = GetParam();
  ThreadPool pool(threads);
  ASSERT_EQ(pool.threads(), threads);
  // One counter per item, plus kMaxN guard items past the end of every job.
  std::vector<std::atomic<int>> hits(2 * kMaxN);
  std::vector<std::atomic<int>> by_participant(threads);
  for (int it = 0; it < kJobs; ++it) {
    const int64_t n = job_n(it), chunk = job_chunk(it);
    for (auto& h : hits) h.store(0, std::memory_order_relaxed);
    struct Ctx {
      std::vector<std::atomic<int>>* hits;
      std::vector<std::atomic<int>>* by;
      int64_t chunk;
      std::atomic<int> bad{0};
    } ctx{&hits, &by_participant, chunk};
    pool.run(n, chunk, [](void* c, int64_t b, int64_t e, int t) {
      auto& x = *static_cast<Ctx*>(c);
      if (t < 0 || t >= int(x.by->size()) || b >= e || e - b > x.chunk || b % x.chunk != 0) x.bad.fetch_add(1);
      else (*x.by)[t].fetch_add(1, std::memory_order_relaxed);
      for (int64_t i = b; i < e; ++i) (*x.hits)[i].fetch_add(1, std::memory_order_relaxed);
    }, &ctx);
    ASSERT_EQ(ctx.bad.load(), 0) << "job " << it << " (n " << n << ", chunk " << chunk
                                 << "): a chunk out of shape or a participant index outside [0, " << threads << ")";
    for (int64_t i = 0; i < int64_t(hits.size()); ++i) {
      const int want = i < n ? 1 : 0;
      ASSERT_EQ(hits[i].load(), want) << "job " << it << " (n " << n << ", chunk " << chunk << ", " << threads
                                      << " threads): item " << i;
    }
  }
  int total = 0;
  for (auto& c : by_participant) total += c.load();
  int want = 0;
  for (int it = 0; it < kJobs; ++it) want += int((job_n(it) + job_chunk(it) - 1) / job_chunk(it));
  EXPECT_EQ(total, want) << "chunks run, over all jobs";
}

TEST_P(ThreadPoolStress, ParallelForSumsMatchTheSerialSum) {
  const int threads = GetParam();
  ThreadPool pool(threads);
  std::vector<int64_t> data(4096);
  for (size_t i = 0; i < data.size(); ++i) data[i] = int64_t(i * 2654435761u % 1000);
  for (int it = 0; it < kJobs / 5; ++it) {
    const int64_t n = 1 + (int64_t(it) * 104729) % int64_t(data.size());
    std::vector<int64_t> partial(threads, 0);  // one slot per participant: no two write the same
    pool.parallel_for(n, [&](int64_t b, int64_t e, int t) {
      for (int64_t i = b; i < e; ++i) partial[t] += data[i];
    });
    int64_t got = 0, want = 0;
    for (int64_t p : partial) got += p;
    for (int64_t i = 0; i < n; ++i) want += data[i];
    ASSERT_EQ(got, want) << "job " << it << ", n " << n << ", " << threads << " threads";
  }
}

TEST_P(ThreadPoolStress, ExceptionIsRethrownAfterEveryOtherChunkRan) {
  const int threads = GetParam();
  ThreadPool pool(threads);
  for (int it = 0; it < 200; ++it) {
    const int64_t n = 16 + it % 16;
    const int64_t bad = it % n;
    std::vector<std::atomic<int>> ran(n);
    EXPECT_THROW(pool.parallel_for(n, [&](int64_t b, int64_t e, int) {
      bool failed = false;
      for (int64_t i = b; i < e; ++i) {
        if (i == bad) failed = true;
        else ran[i].fetch_add(1);
      }
      if (failed) throw std::runtime_error("chunk failed");  // after the chunk's other items
    }), std::runtime_error) << "job " << it;
    for (int64_t i = 0; i < n; ++i) {
      if (i != bad) ASSERT_EQ(ran[i].load(), 1) << "job " << it << ": item " << i << " (the failing item is " << bad << ")";
    }
    // The pool is still usable after a failed job.
    std::atomic<int64_t> count{0};
    pool.parallel_for(n, [&](int64_t b, int64_t e, int) { count.fetch_add(e - b); });
    ASSERT_EQ(count.load(), n) << "job " << it << " after the failure";
  }
}

// The caller finishes its own chunk long before a worker's, so it passes its spinning and yielding
// and sleeps; it must wake when that chunk ends, and return only then.
TEST_P(ThreadPoolStress, CallerSleepsUntilTheLastWorkerChunkEnds) {
  const int threads = GetParam();
  ThreadPool pool(threads);
  struct Flags {
    std::atomic<bool> worker_started{false}, worker_finished{false}, no_worker{false};
  };
  for (int it = 0; it < 20; ++it) {
    Flags f;
    pool.run(2, 1, [](void* c, int64_t, int64_t, int t) {
      auto& x = *static_cast<Flags*>(c);
      if (t != 0) {
        x.worker_started.store(true);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        x.worker_finished.store(true);
        return;
      }
      // The caller's chunk: it holds the caller until a worker has taken the other chunk (bounded).
      const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(120);
      while (!x.worker_started.load()) {
        if (std::chrono::steady_clock::now() > limit) { x.no_worker.store(true); return; }
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
    }, &f);
    ASSERT_FALSE(f.no_worker.load()) << "round " << it << ": no worker took a chunk in 120 s";
    ASSERT_TRUE(f.worker_finished.load()) << "round " << it << ": run() returned before the worker's chunk ended";
  }
}

TEST_P(ThreadPoolStress, PoolsComeAndGo) {
  const int threads = GetParam();
  for (int it = 0; it < 100; ++it) {
    ThreadPool pool(threads);
    std::atomic<int64_t> count{0};
    if (it % 2) pool.parallel_for(64, [&](int64_t b, int64_t e, int) { count.fetch_add(e - b); });
    ASSERT_EQ(count.load(), it % 2 ? 64 : 0) << "pool " << it;
  }  // destroyed idle, right after a job or never used
}

INSTANTIATE_TEST_SUITE_P(Threads, ThreadPoolStress, ::testing::Values(2, 3, 4),
                         [](const auto& info) { return std::to_string(info.param) + "threads"; });

}  // namespace
