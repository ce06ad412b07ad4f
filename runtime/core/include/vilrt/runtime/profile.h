// vilrt/runtime/profile.h — per-run timing records filled by backends when profiling is on.
//
// An ExecutionContext created from an Engine with EngineOptions::profile owns one RunProfile, sized
// at creation (no allocation while running). Backends write one KernelRecord per kernel they run
// and add their host<->device transfer time. Times are steady_clock nanoseconds since the start of
// the run. Thread-safety: written by the thread that calls run(); read after run() returns.
#pragma once

#include <cstdint>
#include <vector>

namespace vilrt::rt {

struct KernelRecord {
  int64_t start_ns = 0, end_ns = 0;  // relative to RunProfile::run_start_ns; end == start: not run
  uint8_t backend = 0;               // index into Engine::backend_names()
};

struct RunProfile {
  int64_t run_start_ns = 0;   // absolute steady_clock time of run() entry
  int64_t run_total_ns = 0;   // run() entry to return
  int64_t upload_ns = 0;      // host -> device copies (0 on the CPU backend)
  int64_t download_ns = 0;    // device -> host copies
  int64_t input_copy_ns = 0;  // copies of caller inputs into the arena (0 when zero-copy)
  int64_t output_copy_ns = 0; // copies of outputs out of the arena (0 when zero-copy)
  std::vector<KernelRecord> kernels;  // one per plan kernel, in plan order
};

// Monotonic clock used by every timing record.
int64_t now_ns() noexcept;

}  // namespace vilrt::rt
