// vilrt/harness/bench.h — the latency harness behind `vilrt bench`: trtexec-style timing of a plan
// on a backend. It takes a compiled plan (the CLI compiles models first), so it builds in a
// runtime-only tree.
//
// Protocol (the paper's, the default): model-only timing (preprocessing, host<->device transfer
// and postprocessing excluded; the transfers are measured and reported apart), batch 1, inputs
// from real files or seeded random (never zeros), `warmup` untimed runs (or warmup_ms of them),
// then `repeats` x `iterations` timed runs, each run timed on its own. FPS of a repeat =
// iterations / its summed latency; reported as mean ± sample SD over the repeats (the paper's
// FPS-1 figure); latency statistics pool every timed run.
//
// Ownership: plain value types; run_bench owns the plan it is given. Thread-safety: run_bench is
// re-entrant (its own engine/context). Failure: vilrt::Error from preparing/running the plan
// (InvalidModel, InvalidArgument, Device) or writing files (Io).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::bench {

struct BenchOptions {
  std::string model = "litevilnet";  // what is timed, for the report (a plan file, an ONNX file, 'litevilnet')
  std::string plan_file;             // the plan file it came from; empty = compiled in-process
  std::string backend = "cpu";       // cpu | vulkan | auto
  bool bf16 = false;                 // CPU: BF16 dot products for the GEMM convs (EngineOptions::cpu.bf16)
  bool fuse = true;                  // CPU: pointwise->depthwise fusion (EngineOptions::cpu.fuse)
  int warmup = 10;                   // untimed runs before each repeat
  double warmup_ms = 0;              // > 0: warm up for this long instead of `warmup` runs
  int iterations = 50;               // timed runs per repeat
  int repeats = 3;
  int threads = 0;                   // 0 = all cores
  rt::CpuIsa isa = rt::CpuIsa::Auto;
  rt::FallbackPolicy fallback = rt::FallbackPolicy::AllowCpu;
  std::filesystem::path inputs_dir;  // NAME.f32 raw files; empty = seeded random
  uint64_t seed = 1234;
  bool end_to_end = false;           // time includes copying inputs in and outputs out
  bool profile = false;              // per-kernel table (separate, profiled runs)
  std::filesystem::path trace_file;  // Chrome-trace / Perfetto JSON of one profiled run
  std::filesystem::path save_outputs_dir;  // write NAME.f32 of the last run's outputs
  bool measure_peak = true;          // measure the FMA peak to report the fraction of it
  bool winograd = true;              // CPU: Winograd F(4x4, 3x3) where it applies (CpuOptions::winograd)
  bool huge_pages = true;            // arena and large scratch on huge pages where granted (EngineOptions::huge_pages)
};

struct LatencyStats {
  double min = 0, median = 0, mean = 0, p90 = 0, p99 = 0, max = 0, sd = 0;
};

struct KernelProfile {
  uint32_t index = 0;
  std::string name, kind, shape, backend;
  double ms = 0, percent = 0, gmacs_per_s = 0, macs = 0;
  std::string impl;          // what the CPU backend ran (cpu::KernelImpl::impl: conv_gemm, conv_winograd, ...); "" elsewhere
  double ms_1thread = 0;     // the same kernel on a 1-thread engine, profiled in alternation (0 = not measured)
  double efficiency = 0;     // parallel efficiency ms_1thread / (threads * ms); 0 = not measured
};

struct BenchResult {
  // what ran
  std::string model, plan_file, backend, device, precision, isa, cpu_model, engine_line, fallback_note;
  int threads = 0;
  std::vector<int64_t> shape;  // H, W of the first input
  uint64_t plan_hash = 0;
  double engine_create_ms = 0;  // rt::Engine::create (verify, hash, backend prepare)
  size_t kernels = 0;
  double gmac = 0;             // per inference (plan kernels' MACs)
  bool end_to_end = false;
  std::string input_source;
  // timings
  std::vector<double> fps;                  // per repeat
  double fps_mean = 0, fps_sd = 0;
  LatencyStats latency_ms;
  std::vector<double> samples_ms;
  double cpu_user_ms_per_run = 0, cpu_sys_ms_per_run = 0;  // process CPU time per timed run
  double input_copy_ms = 0, upload_ms = 0, download_ms = 0, output_copy_ms = 0;  // means (profiled runs)
  double gmacs_per_s = 0;       // at the median latency
  double peak_gflops = 0;       // measured FMA peak (0 = not measured)
  double peak_fraction = 0;     // 2*GMAC/s / peak GFLOP/s
  // memory
  uint64_t arena_bytes = 0, weight_bytes = 0, plan_weight_bytes = 0, context_bytes = 0, peak_rss_bytes = 0;
  // profile
  std::vector<KernelProfile> profile;
  double profile_total_ms = 0, profile_kernel_sum_ms = 0;
  double profile_total_ms_1thread = 0;  // the whole run on the 1-thread engine (0 = not measured)
  // outputs of the last run (name, max |x|, mean)
  struct OutputSummary { std::string name; std::string shape; double min = 0, max = 0, mean = 0; };
  std::vector<OutputSummary> outputs;
};

// measure.cpp: creates the engine, times the repeats, profiles, summarises the outputs.
BenchResult run_bench(plan::Plan p, const BenchOptions& o);
// report.cpp: the human-readable report `vilrt bench` prints.
std::string format_results(const BenchResult& r);
// json.cpp: the --export-json document, and the Chrome-trace / Perfetto document of one profiled run.
std::string results_json(const BenchResult& r);
std::string trace_json(const plan::Plan& p, const rt::RunProfile& profile, const std::string& backend);

// FMA-bound kernel on `threads` threads: GFLOP/s (2 flops per FMA lane). ~0.3 s.
double measure_fma_peak(int threads);

// Latency statistics of samples (sample SD; nearest-rank percentiles).
LatencyStats latency_stats(std::vector<double> samples);

}  // namespace vilrt::bench
