// vilrt bench — the paper's latency protocol, trtexec style (the harness: runtime/harness,
// vilrt/harness/bench.h): model-only by default; a model that is not a plan is compiled in-process
// first; --end-to-end times the whole robot pipeline (preprocess -> model -> postprocess) on a real
// frame instead.
#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "commands.h"
#include "model_io.h"
#ifdef VILRT_HAVE_COMPILER
#include "vilrt/compiler/compile.h"
#include "vilrt/models/litevilnet.h"
#endif
#include "vilrt/error.h"
#include "vilrt/harness/bench.h"
#ifdef VILRT_HAVE_FMA_CHECK
#include "vilrt/bench/fma_check.h"
#endif
#include "vilrt/harness/contexts.h"
#include "vilrt/vilrt.h"

namespace vilrt::cli {

namespace {
struct BenchArgs {
  bench::BenchOptions o;
  std::vector<int64_t> hw;  // --shape
  bool fp16 = false;
  std::string precision;  // --precision; empty = from --fp16 / --bf16
  std::string shape, isa = "auto", fallback = "allow-cpu", inputs, trace, json, save;
  bool peak_only = false, no_peak = false, end_to_end = false, no_fuse = false, no_winograd = false, no_huge_pages = false;
  int contexts = 0;  // --contexts N (0 = the single-context protocol)
  // --end-to-end frame (default: the KITTI scan 000001 in the shared data folder)
  std::string rgb, lidar, calib, depth, depth_format = "kitti";
};

std::string data_file(const std::string& rel) { return (std::filesystem::path(VILRT_DEFAULT_DATA_DIR) / rel).string(); }

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

double sd_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// The plan to time: a plan file as it is; the built-in model or an ONNX / .vgraph file compiled
// in-process for the chosen backend (384x1248 unless --shape says otherwise).
plan::Plan bench_plan(BenchArgs& a) {
  auto& o = a.o;
  if (o.model != "litevilnet" && is_plan_file(o.model)) {
    o.plan_file = o.model;
    plan::Plan p = plan::load_plan(o.model);
    const auto& s = p.inputs.empty() ? Shape{} : p.inputs[0].shape;
    if (a.hw.size() == 2 && (s.size() != 4 || s[2] != a.hw[0] || s[3] != a.hw[1]))
      fail(ErrorCategory::InvalidArgument, "bench: --shape {}x{} given, but plan '{}' is compiled for {}", a.hw[0], a.hw[1], o.model, shape_str(s));
    return p;
  }
#ifndef VILRT_HAVE_COMPILER
  fail(ErrorCategory::InvalidArgument,
       "bench: '{}' is not a plan file, and this lean runtime has no compiler: compile it on the host ('vilrt compile')",
       o.model);
#else
  ir::Graph g;
  if (o.model == "litevilnet") {
    models::LiteViLNetOptions mo;
    mo.height = a.hw.size() == 2 ? a.hw[0] : 384;
    mo.width = a.hw.size() == 2 ? a.hw[1] : 1248;
    g = models::build_litevilnet(mo);
  } else {
    if (!std::filesystem::exists(o.model))
      fail(ErrorCategory::Io, "bench: '{}' does not exist (a .plan, .onnx or .vgraph file, or 'litevilnet')", o.model);
    g = load_model(o.model);
  }
  compiler::CompileOptions co;
  co.fp16 = a.fp16 || o.bf16;
  co.bf16 = o.bf16;  // --bf16: a bf16 plan
  if (!a.precision.empty()) {
    co.fp16 = a.precision != "fp32";
    co.bf16 = a.precision == "bf16";
  }
  co.backend = o.backend == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu;
  if (co.backend == plan::Backend::Cpu) co.layout = compiler::LayoutPolicy::Plain;
  return compiler::compile(g, co).plan;
#endif
}

#ifdef VILRT_HAVE_API
void end_to_end(const BenchArgs& a) {
  if (!a.o.model.ends_with(".plan") && !std::filesystem::exists(a.o.model))
    fail(ErrorCategory::InvalidArgument, "bench --end-to-end takes a compiled plan file, got '{}'", a.o.model);
  FrameFiles files;
  files.rgb = a.rgb.empty() ? data_file("kitti_object/image_2/000001.png") : a.rgb;
  if (a.depth.empty()) {
    files.lidar = a.lidar.empty() ? data_file("kitti_object/velodyne/000001.bin") : a.lidar;
    files.calib = a.calib.empty() ? data_file("kitti_object/calib/000001.txt") : a.calib;
  } else {
    files.depth = a.depth;
    files.calib = a.calib;
    files.depth_format = parse_depth_format(a.depth_format);
  }
  const LoadedFrame frame = load_frame(files);
  rt::EngineOptions eo;
  eo.backend = a.o.backend;
  eo.threads = a.o.threads;
  eo.fallback = a.fallback == "strict" ? rt::FallbackPolicy::Strict : rt::FallbackPolicy::AllowCpu;
  eo.log_config = false;
  Pipeline pipe = Pipeline::open(a.o.model, PipelineOptions{}, eo);
  fmt::print("{}", pipe.describe());
  fmt::print("frame     {} {}x{} ({})\n", frame.id, frame.bgr.cols, frame.bgr.rows,
             frame.lidar ? fmt::format("LiDAR, {} points", frame.points.size()) : std::string("depth"));
  const Frame f = frame.frame();
  std::vector<double> fps;
  std::vector<Latency> all;
  for (int r = 0; r < a.o.repeats; ++r) {
    const auto lat = time_end_to_end(pipe, f, a.o.warmup, a.o.iterations);
    double total = 0;
    for (const auto& l : lat) total += l.total_ms;
    fps.push_back(1000.0 * double(lat.size()) / total);
    all.insert(all.end(), lat.begin(), lat.end());
  }
  fmt::print("end to end (preprocess + model + postprocess), {} repeats x {} runs after {} warm-up runs each\n",
             a.o.repeats, a.o.iterations, a.o.warmup);
  fmt::print("FPS       {:.3f} ± {:.3f} (mean ± sample SD over repeats)\n", mean_of(fps), sd_of(fps));
  fmt::print("{}", format_latency_summary(summarize(all)));
}
#endif
}  // namespace

void add_bench(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  auto* c = app.add_subcommand("bench", "Time a plan (model-only FPS protocol: batch 1, mean ± SD over 3 repeats)");
  auto& o = a->o;
  c->add_option("model", o.model, "FILE.plan, FILE.onnx or 'litevilnet' (built-in, compiled in-process)");
  c->add_option("--backend", o.backend, "cpu | vulkan | auto (the plan's)")->default_val("cpu");
  c->add_option("--shape", a->shape, "HxW (built-in/ONNX; checked against a plan)");
  c->add_option("--precision", a->precision, "built-in/ONNX: compile at fp32 | fp16 | bf16 (see vilrt compile)")
      ->check(CLI::IsMember({"fp32", "fp16", "bf16"}));
  c->add_flag("--fp16", a->fp16, "built-in/ONNX: the same as --precision fp16");
  c->add_flag("--bf16", o.bf16,
              "the same as --precision bf16 (built-in/ONNX); on an fp16 plan file, BF16 dot products for its convs where the CPU has them");
  c->add_flag("--no-fuse", a->no_fuse, "CPU: no pointwise->depthwise fusion");
  c->add_option("--warmup", o.warmup, "untimed runs before each repeat")->default_val(10);
  c->add_option("--warmup-ms", o.warmup_ms, "warm up for this many ms instead of --warmup runs");
  c->add_option("--iterations", o.iterations, "timed runs per repeat")->default_val(50);
  c->add_option("--repeats", o.repeats, "repeats; FPS is mean ± SD over them")->default_val(3);
  c->add_option("--threads", o.threads, "CPU threads (0 = all cores)")->default_val(0);
  c->add_option("--isa", a->isa, "CPU ISA: auto | avx512 | avx2 | neon-fp16 | neon | scalar")->default_val("auto");
  c->add_option("--fallback", a->fallback, "allow-cpu | strict")->default_val("allow-cpu");
  c->add_option("--inputs", a->inputs, "directory of NAME.f32 raw inputs (default: seeded random)");
  c->add_option("--seed", o.seed, "seed of the random inputs");
  c->add_flag("--with-copies", o.end_to_end, "model-only timing plus the input/output copies");
  c->add_flag("--end-to-end", a->end_to_end, "time the whole pipeline on a real frame (preprocess, model, postprocess)");
  c->add_option("--rgb", a->rgb, "--end-to-end: camera image (default: KITTI scan 000001)");
  c->add_option("--lidar", a->lidar, "--end-to-end: velodyne .bin");
  c->add_option("--calib", a->calib, "--end-to-end: calib file");
  c->add_option("--depth", a->depth, "--end-to-end: 16-bit depth PNG instead of LiDAR");
  c->add_option("--depth-format", a->depth_format, "kitti | orfd");
  c->add_flag("--profile", o.profile, "per-kernel table (times add up to the total)");
  c->add_option("--trace", a->trace, "write Chrome-trace / Perfetto JSON of one run");
  c->add_option("--export-json", a->json, "write every figure as JSON");
  c->add_option("--save-outputs", a->save, "write the outputs as NAME.f32 into this directory");
  c->add_option("--contexts", a->contexts, "N contexts of one engine on N threads: aggregate FPS, per-context latency, "
                                           "outputs checked bit-identical against a single-context run")
      ->check(CLI::Range(1, 256));
  c->add_flag("--peak", a->peak_only, "only measure the machine's FMA peak");
  c->add_flag("--no-peak", a->no_peak, "skip the FMA peak measurement");
  c->add_flag("--no-winograd", a->no_winograd, "CPU: every 3x3 conv on the GEMM conv (no Winograd F(4x4, 3x3))");
  c->add_flag("--no-huge-pages", a->no_huge_pages, "the arena and large scratch on ordinary pages (no transparent huge pages advised)");
  c->callback([a] {
    auto& o = a->o;
    if (a->peak_only) {
      const int t = o.threads > 0 ? o.threads : int(std::thread::hardware_concurrency());
      const double peak = bench::measure_fma_peak(t);
      fmt::print("FMA peak: {:.1f} GFLOP/s FP32 on {} thread(s)\n", peak, t);
#ifdef VILRT_HAVE_FMA_CHECK
      // The independent check (bench/cpu/fma_peak.cpp); the two must agree within 5 %.
      const auto chk = bench::check::fma_peak_asm(t);
      if (chk.gflops > 0 && peak > 0) {
        const double rel = (peak - chk.gflops) / chk.gflops;
        fmt::print("FMA check: {:.1f} GFLOP/s FP32 on {} thread(s) ({} inline asm): harness/check = {:.3f}, {}\n",
                   chk.gflops, t, chk.isa, peak / chk.gflops,
                   std::fabs(rel) <= 0.05 ? "agree within 5%" : "DISAGREE by more than 5% (a loaded machine or a spilled loop)");
      }
#endif
      return;
    }
    if (!a->shape.empty()) {
      const auto x = a->shape.find('x');
      if (x == std::string::npos) fail(ErrorCategory::InvalidArgument, "--shape wants HxW, got '{}'", a->shape);
      try {
        a->hw = {std::stoll(a->shape.substr(0, x)), std::stoll(a->shape.substr(x + 1))};
      } catch (const std::exception&) {
        fail(ErrorCategory::InvalidArgument, "--shape wants HxW, got '{}'", a->shape);
      }
    }
    if (!rt::parse_cpu_isa(a->isa, o.isa))
      fail(ErrorCategory::InvalidArgument, "--isa: auto | avx512 | avx2 | neon-fp16 | neon | scalar, got '{}'", a->isa);
    if (a->fallback != "allow-cpu" && a->fallback != "strict")
      fail(ErrorCategory::InvalidArgument, "--fallback: allow-cpu | strict, got '{}'", a->fallback);
    o.fallback = a->fallback == "strict" ? rt::FallbackPolicy::Strict : rt::FallbackPolicy::AllowCpu;
    o.inputs_dir = a->inputs;
    o.trace_file = a->trace;
    o.save_outputs_dir = a->save;
    o.measure_peak = !a->no_peak;
    o.fuse = !a->no_fuse;
    o.winograd = !a->no_winograd;
    o.huge_pages = !a->no_huge_pages;
    if (a->end_to_end) {
#ifdef VILRT_HAVE_API
      end_to_end(*a);
      return;
#else
      fail(ErrorCategory::Unsupported, "bench --end-to-end needs the embedding API, which this build leaves out");
#endif
    }
    if (a->contexts > 0) {
      const bench::ContextsResult r = bench::run_contexts_bench(bench_plan(*a), o, a->contexts);
      fmt::print("{}", bench::format_contexts(r));
      if (!r.bit_identical())
        fail(ErrorCategory::Internal, "bench --contexts {}: outputs differ across contexts ({} of {} runs; first: {})",
             a->contexts, r.mismatched_runs, r.compared_runs, r.first_mismatch);
      return;
    }
    const bench::BenchResult r = bench::run_bench(bench_plan(*a), o);
    fmt::print("{}", bench::format_results(r));
    if (!a->json.empty()) {
      std::ofstream f(a->json);
      if (!f) fail(ErrorCategory::Io, "cannot write '{}'", a->json);
      f << bench::results_json(r) << "\n";
    }
  });
}

}  // namespace vilrt::cli
