// `vilrt bench --contexts N`: N contexts of one engine on N threads, outputs checked bitwise
// against a single-context run (vilrt/harness/contexts.h).
#include "vilrt/harness/contexts.h"

#include <fmt/format.h>

#include <barrier>
#include <chrono>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

#include "vilrt/error.h"

namespace vilrt::bench {

namespace {

using Clock = std::chrono::steady_clock;

std::vector<Tensor> make_inputs(const rt::Engine& e, const BenchOptions& o, std::string& source) {
  std::vector<Tensor> v;
  uint64_t seed = o.seed;
  for (const auto& in : e.inputs()) {
    if (!o.inputs_dir.empty()) {
      v.push_back(load_raw_f32(o.inputs_dir / (in.name + ".f32"), in.shape));
      source = "files in " + o.inputs_dir.string();
    } else {
      Tensor t(in.shape);
      fill_uniform(t, seed++, -1.f, 1.f);
      v.push_back(std::move(t));
      source = fmt::format("seeded uniform [-1, 1) (seed {})", o.seed);
    }
  }
  return v;
}

}  // namespace

ContextsResult run_contexts_bench(plan::Plan p, const BenchOptions& o, int contexts) {
  if (contexts < 1) fail(ErrorCategory::InvalidArgument, "bench: --contexts {} (expected >= 1)", contexts);
  rt::EngineOptions eo;
  eo.backend = o.backend;
  eo.threads = o.threads;
  eo.cpu.isa = o.isa;
  eo.cpu.bf16 = o.bf16;
  eo.cpu.fuse = o.fuse;
  eo.fallback = o.fallback;
  eo.log_config = false;
  const auto engine = rt::Engine::create(std::move(p), eo);
  ContextsResult r;
  r.backend = engine->primary_backend();
  r.engine_line = engine->describe();
  r.contexts = contexts;
  r.threads_per_context = engine->options().threads;
  r.warmup = o.warmup;
  r.runs_per_context = o.repeats * o.iterations;
  const std::vector<Tensor> inputs = make_inputs(*engine, o, r.input_source);
  const auto& outs = engine->outputs();

  // The single-context run every other output is compared with.
  std::vector<std::vector<float>> want;
  {
    auto ctx = engine->create_context();
    for (size_t i = 0; i < inputs.size(); ++i) ctx->set_input(engine->inputs()[i].name, rt::ConstTensorView(inputs[i]));
    ctx->run();
    for (const auto& t : outs) {
      const auto s = ctx->output(t.name);
      want.emplace_back(s.begin(), s.end());
    }
  }

  std::vector<std::unique_ptr<rt::ExecutionContext>> ctxs;
  for (int c = 0; c < contexts; ++c) {
    ctxs.push_back(engine->create_context());
    for (size_t i = 0; i < inputs.size(); ++i) ctxs.back()->set_input(engine->inputs()[i].name, rt::ConstTensorView(inputs[i]));
  }
  std::vector<std::vector<double>> samples(static_cast<size_t>(contexts));
  std::vector<uint64_t> mismatches(static_cast<size_t>(contexts), 0);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(contexts));
  std::mutex mu;
  std::barrier start(contexts + 1), finish(contexts + 1);
  auto worker = [&](int c) {
    rt::ExecutionContext& ctx = *ctxs[size_t(c)];
    auto& lat = samples[size_t(c)];
    lat.reserve(size_t(r.runs_per_context));
    bool failed = false;
    try {
      for (int i = 0; i < o.warmup; ++i) ctx.run();
    } catch (...) {
      errors[size_t(c)] = std::current_exception();
      failed = true;
    }
    start.arrive_and_wait();
    for (int i = 0; i < r.runs_per_context && !failed; ++i) {
      try {
        const auto t0 = Clock::now();
        ctx.run();
        lat.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      } catch (...) {
        errors[size_t(c)] = std::current_exception();
        failed = true;
        break;
      }
      for (size_t k = 0; k < outs.size(); ++k) {
        const auto got = ctx.output(outs[k].name);
        if (got.size() == want[k].size() && std::memcmp(got.data(), want[k].data(), got.size() * sizeof(float)) == 0) continue;
        ++mismatches[size_t(c)];
        std::lock_guard lock(mu);
        if (r.first_mismatch.empty()) {
          size_t j = 0;
          while (j < got.size() && std::memcmp(&got[j], &want[k][j], sizeof(float)) == 0) ++j;
          r.first_mismatch = fmt::format("context {} run {} output '{}' element {}: {} vs {} (single context)", c, i,
                                         outs[k].name, j, j < got.size() ? got[j] : 0.f, j < got.size() ? want[k][j] : 0.f);
        }
        break;
      }
    }
    finish.arrive_and_wait();
  };
  std::vector<std::thread> threads;
  for (int c = 0; c < contexts; ++c) threads.emplace_back(worker, c);
  start.arrive_and_wait();
  const auto t0 = Clock::now();
  finish.arrive_and_wait();
  r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (auto& t : threads) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  uint64_t runs = 0;
  for (int c = 0; c < contexts; ++c) {
    runs += samples[size_t(c)].size();
    r.latency_ms.push_back(latency_stats(samples[size_t(c)]));
    r.mismatched_runs += mismatches[size_t(c)];
  }
  r.compared_runs = runs;
  r.fps_aggregate = r.wall_s > 0 ? double(runs) / r.wall_s : 0;
  return r;
}

std::string format_contexts(const ContextsResult& r) {
  std::string s = r.engine_line + "\n";
  s += fmt::format("contexts  {} of one engine on {} threads ({} CPU worker thread(s) per context), inputs {}\n", r.contexts,
                   r.contexts, r.threads_per_context, r.input_source);
  s += fmt::format("runs      {} warm-up + {} timed per context\n", r.warmup, r.runs_per_context);
  s += fmt::format("aggregate {:.2f} FPS ({} runs in {:.3f} s)\n", r.fps_aggregate, r.compared_runs, r.wall_s);
  for (size_t c = 0; c < r.latency_ms.size(); ++c) {
    const auto& l = r.latency_ms[c];
    s += fmt::format("context {:<2} latency ms: median {:.3f}  p90 {:.3f}  p99 {:.3f}  min {:.3f}  max {:.3f}\n", c, l.median,
                     l.p90, l.p99, l.min, l.max);
  }
  if (r.bit_identical())
    s += fmt::format("outputs bit-identical across {} contexts ({} runs compared with a single-context run)\n", r.contexts,
                     r.compared_runs);
  else
    s += fmt::format("outputs DIFFER across contexts: {} of {} runs; first: {}\n", r.mismatched_runs, r.compared_runs,
                     r.first_mismatch);
  return s;
}

}  // namespace vilrt::bench
