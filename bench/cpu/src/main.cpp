// vilrt-bench: the `vilrt bench` logic as a standalone tool (same options), for bench/ scripts.
#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <thread>

#include "vilrt/bench/bench.h"
#include "vilrt/error.h"

int main(int argc, char** argv) {
  CLI::App app{"vilrt-bench: time a plan (or the built-in LiteViLNet / an ONNX file) like trtexec"};
  vilrt::bench::BenchOptions o;
  std::string shape, isa = "auto", fallback = "allow-cpu", inputs, trace, json, save;
  bool peak_only = false, no_peak = false;
  app.add_option("model", o.model, "FILE.plan, FILE.onnx or 'litevilnet'")->required();
  app.add_option("--backend", o.backend, "cpu | vulkan | auto");
  app.add_option("--shape", shape, "HxW (builtin/onnx; checked against a plan)");
  app.add_flag("--fp16", o.fp16, "compile an FP16-storage plan (builtin/onnx)");
  app.add_flag("--bf16", o.bf16, "CPU: AVX-512 BF16 dot products for the GEMM convs (where the CPU has them)");
  bool no_fuse = false;
  app.add_flag("--no-fuse", no_fuse, "CPU: no pointwise->depthwise fusion");
  app.add_option("--warmup", o.warmup, "untimed runs before each repeat");
  app.add_option("--warmup-ms", o.warmup_ms, "warm up for this many ms instead");
  app.add_option("--iterations", o.iterations, "timed runs per repeat");
  app.add_option("--repeats", o.repeats, "repeats (FPS mean ± SD over them)");
  app.add_option("--threads", o.threads, "CPU threads (0 = all cores)");
  app.add_option("--isa", isa, "auto | avx512 | avx2 | scalar");
  app.add_option("--fallback", fallback, "allow-cpu | strict");
  app.add_option("--inputs", inputs, "directory of NAME.f32 raw inputs (default: seeded random)");
  app.add_option("--seed", o.seed, "seed of the random inputs");
  app.add_flag("--end-to-end", o.end_to_end, "include input/output copies in the timing");
  app.add_flag("--profile", o.profile, "per-kernel table");
  app.add_option("--trace", trace, "write a Chrome-trace / Perfetto JSON of one run");
  app.add_option("--export-json", json, "write every figure as JSON");
  app.add_option("--save-outputs", save, "write the outputs as NAME.f32 into this directory");
  app.add_flag("--peak", peak_only, "only measure the FMA peak");
  app.add_flag("--no-peak", no_peak, "skip the FMA peak measurement");
  if (argc > 1 && std::string(argv[1]) == "--peak") {
    int threads = 0;
    for (int i = 2; i + 1 < argc; ++i)
      if (std::string(argv[i]) == "--threads") threads = std::atoi(argv[i + 1]);
    if (threads <= 0) threads = int(std::thread::hardware_concurrency());
    fmt::print("FMA peak: {:.1f} GFLOP/s FP32 on {} thread(s)\n", vilrt::bench::measure_fma_peak(threads), threads);
    return 0;
  }
  CLI11_PARSE(app, argc, argv);
  try {
    if (!shape.empty()) {
      const auto x = shape.find('x');
      if (x == std::string::npos) throw vilrt::Error(vilrt::ErrorCategory::InvalidArgument, "--shape wants HxW, got '" + shape + "'");
      o.shape = {std::stoll(shape.substr(0, x)), std::stoll(shape.substr(x + 1))};
    }
    if (isa == "auto") o.isa = vilrt::rt::CpuIsa::Auto;
    else if (isa == "avx512") o.isa = vilrt::rt::CpuIsa::Avx512;
    else if (isa == "avx2") o.isa = vilrt::rt::CpuIsa::Avx2;
    else if (isa == "scalar") o.isa = vilrt::rt::CpuIsa::Scalar;
    else throw vilrt::Error(vilrt::ErrorCategory::InvalidArgument, "--isa: auto | avx512 | avx2 | scalar");
    o.fallback = fallback == "strict" ? vilrt::rt::FallbackPolicy::Strict : vilrt::rt::FallbackPolicy::AllowCpu;
    o.inputs_dir = inputs;
    o.trace_file = trace;
    o.export_json = json;
    o.save_outputs_dir = save;
    o.measure_peak = !no_peak;
    o.fuse = !no_fuse;
    return vilrt::bench::run_bench_cli(o);
  } catch (const std::exception& e) {
    fmt::print(stderr, "vilrt-bench: error: {}\n", e.what());
    return 2;
  }
}
