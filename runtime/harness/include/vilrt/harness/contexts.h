// vilrt/harness/contexts.h — `vilrt bench PLAN --contexts N` (trtexec's --streams): N execution
// contexts of one Engine on N threads, every context on the same inputs. Reports the aggregate FPS
// (all contexts' timed runs over the wall time of the timed phase) and each context's latency, and
// checks that every output of every timed run is bit-identical to a single-context run made first.
//
// Ownership: plain value types; run_contexts_bench owns the plan. Thread-safety: re-entrant (its
// own engine, contexts and threads, joined before it returns). Failure: vilrt::Error from preparing
// or running the plan (as run_bench), InvalidArgument for contexts < 1; an exception in a worker
// thread is rethrown on the caller's after every thread is joined.
#pragma once

#include <string>
#include <vector>

#include "vilrt/harness/bench.h"

namespace vilrt::bench {

struct ContextsResult {
  std::string backend, engine_line, input_source;
  int contexts = 0, threads_per_context = 0;
  int warmup = 0, runs_per_context = 0;        // runs_per_context = repeats x iterations, each timed
  double wall_s = 0, fps_aggregate = 0;        // timed phase: first start to last finish
  std::vector<LatencyStats> latency_ms;        // per context
  uint64_t compared_runs = 0, mismatched_runs = 0;
  std::string first_mismatch;                  // context, run, output, element: got vs want ("" = none)
  bool bit_identical() const { return mismatched_runs == 0 && compared_runs > 0; }
};

// Uses o.backend, threads, isa, bf16, fuse, fallback, inputs_dir, seed, warmup, iterations, repeats.
ContextsResult run_contexts_bench(plan::Plan p, const BenchOptions& o, int contexts);
std::string format_contexts(const ContextsResult& r);

}  // namespace vilrt::bench
