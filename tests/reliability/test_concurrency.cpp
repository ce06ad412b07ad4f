// Concurrency: several ExecutionContexts of one Engine on several threads, contexts created and
// destroyed while others run, and two engines on one Vulkan device. Every output of every run must
// be bit-identical to a single-thread run of the same engine (each backend's kernels are
// deterministic for a fixed thread count; contexts share only the immutable engine).
// LiteViLNet at 64x96 (seeded weights). The CPU runs 4 x 200 in the fast suite; on lavapipe (a CPU
// Vulkan driver, about 0.2-1 s per run on a loaded 2-core machine) the fast suite runs 4 x 10 and
// test_reliability_concurrency_slow (label slow) the full 4 x 200. The TSan build (about 20x slower
// per run) runs 4 x 20 on the CPU and 4 x 4 on Vulkan: the race detector needs the threads to
// overlap, not hundreds of runs (tests/reliability/CMakeLists.txt).
#ifndef VILRT_VK_RUNS
#define VILRT_VK_RUNS 10
#endif
#ifndef VILRT_CPU_RUNS
#define VILRT_CPU_RUNS 200
#endif
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <thread>

#include "small_plan.h"
#include "vilrt/error.h"

namespace vilrt {
namespace {

using reltest::small_plan;

const std::vector<Tensor>& inputs_for(const rt::Engine& e) {
  static const std::vector<Tensor> in = reltest::small_inputs(e);
  return in;
}

// The engine, or nullptr when the backend has no device here.
std::shared_ptr<const rt::Engine> make_engine(const std::string& backend, bool fp16 = false) {
  rt::EngineOptions eo;
  eo.backend = backend;
  eo.threads = 1;  // one worker per context: 4 contexts on 2 cores already oversubscribe
  eo.fallback = rt::FallbackPolicy::Strict;
  eo.vulkan.pipeline_cache_dir = "-";
  eo.log_config = false;
  try {
    return rt::Engine::create(small_plan(fp16), eo);
  } catch (const Error& e) {
    if (e.category() == ErrorCategory::Device) return nullptr;
    throw;
  }
}

std::unique_ptr<rt::ExecutionContext> bound_context(const rt::Engine& e) {
  auto ctx = e.create_context();
  const auto& in = inputs_for(e);
  for (size_t i = 0; i < in.size(); ++i) ctx->set_input(e.inputs()[i].name, rt::ConstTensorView(in[i]));
  return ctx;
}

std::vector<float> single_run(const rt::Engine& e) {
  auto ctx = bound_context(e);
  ctx->run();
  const auto o = ctx->output("logits");
  return {o.begin(), o.end()};
}

bool same_bits(std::span<const float> a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), b.size() * sizeof(float)) == 0;
}

// `contexts` threads, each with its own context, `runs` inferences each; returns the mismatches.
int run_threads(const rt::Engine& e, const std::vector<float>& want, int contexts, int runs) {
  std::atomic<int> bad{0};
  std::vector<std::unique_ptr<rt::ExecutionContext>> ctxs;
  for (int c = 0; c < contexts; ++c) ctxs.push_back(bound_context(e));
  std::vector<std::thread> th;
  for (int c = 0; c < contexts; ++c)
    th.emplace_back([&, c] {
      for (int i = 0; i < runs; ++i) {
        ctxs[size_t(c)]->run();
        if (!same_bits(ctxs[size_t(c)]->output("logits"), want)) ++bad;
      }
    });
  for (auto& t : th) t.join();
  return bad.load();
}

class Concurrency : public ::testing::TestWithParam<const char*> {};

TEST_P(Concurrency, FourContextsOnFourThreadsAreBitIdentical) {
  const auto e = make_engine(GetParam());
  if (!e) GTEST_SKIP() << GetParam() << ": no device here";
  const auto want = single_run(*e);
  const int runs = std::string(GetParam()) == "cpu" ? VILRT_CPU_RUNS : VILRT_VK_RUNS;
  EXPECT_EQ(run_threads(*e, want, 4, runs), 0) << "runs differing from the single-thread run (of " << 4 * runs << ")";
}

TEST_P(Concurrency, ContextsCreatedAndDestroyedWhileOthersRun) {
  const auto e = make_engine(GetParam());
  if (!e) GTEST_SKIP() << GetParam() << ": no device here";
  const auto want = single_run(*e);
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, runs{0};
  std::vector<std::thread> runners;
  for (int c = 0; c < 2; ++c)
    runners.emplace_back([&] {
      auto ctx = bound_context(*e);
      while (!stop) {
        ctx->run();
        ++runs;
        if (!same_bits(ctx->output("logits"), want)) ++bad;
      }
    });
  // churn: contexts created, run twice and destroyed while the runners go on
  const int churn = std::string(GetParam()) == "cpu" ? std::max(5, VILRT_CPU_RUNS / 8) : 5;
  for (int i = 0; i < churn; ++i) {
    auto ctx = bound_context(*e);
    for (int k = 0; k < 2; ++k) {
      ctx->run();
      if (!same_bits(ctx->output("logits"), want)) ++bad;
    }
  }
  stop = true;
  for (auto& t : runners) t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(runs.load(), 0);
}

INSTANTIATE_TEST_SUITE_P(All, Concurrency, ::testing::Values("cpu", "vulkan"), [](const auto& i) { return std::string(i.param); });

TEST(ConcurrencyVulkan, TwoEnginesOnOneDevice) {
  // an FP32 and an FP16-storage engine of the same network, on the same device, run at once
  auto a = make_engine("vulkan", false);
  const auto b = make_engine("vulkan", true);
  if (!a || !b) GTEST_SKIP() << "vulkan: no device here";
  ASSERT_EQ(a->primary_backend(), "vulkan");
  ASSERT_EQ(b->primary_backend(), "vulkan");
  const auto want_a = single_run(*a), want_b = single_run(*b);
  std::atomic<int> bad_a{0}, bad_b{0};
  const int runs = std::max(2, VILRT_VK_RUNS / 5);
  std::thread ta([&] { bad_a = run_threads(*a, want_a, 2, runs); });
  std::thread tb([&] { bad_b = run_threads(*b, want_b, 2, runs); });
  ta.join();
  tb.join();
  EXPECT_EQ(bad_a.load(), 0);
  EXPECT_EQ(bad_b.load(), 0);
  // destroying one engine leaves the other working
  auto ctx_b = bound_context(*b);
  a.reset();
  ctx_b->run();
  EXPECT_TRUE(same_bits(ctx_b->output("logits"), want_b));
}

}  // namespace
}  // namespace vilrt
