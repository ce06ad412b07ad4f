// `vilrt bench`: load/compile, bind inputs, warm up, time repeats, profile, report.
#include "vilrt/bench/bench.h"

#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <thread>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/onnx/importer.h"

namespace vilrt::bench {

namespace detail {
float fma_loop_avx512(int64_t iters);
float fma_loop_avx2(int64_t iters);
}  // namespace detail

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct CpuTimes { double user_ms = 0, sys_ms = 0; };
CpuTimes cpu_times() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return {u.ru_utime.tv_sec * 1e3 + u.ru_utime.tv_usec / 1e3, u.ru_stime.tv_sec * 1e3 + u.ru_stime.tv_usec / 1e3};
}
uint64_t peak_rss() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return uint64_t(u.ru_maxrss) * 1024;
}

bool ends_with(const std::string& s, const std::string& x) { return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0; }

plan::Plan make_plan(const BenchOptions& o, std::string& plan_file) {
  if (ends_with(o.model, ".plan")) {
    plan_file = o.model;
    return plan::load_plan(o.model);
  }
  const int64_t h = o.shape.size() == 2 ? o.shape[0] : 384, w = o.shape.size() == 2 ? o.shape[1] : 1248;
  ir::Graph g;
  if (o.model == "litevilnet") {
    models::LiteViLNetOptions mo;
    mo.height = h;
    mo.width = w;
    g = models::build_litevilnet(mo);
  } else if (ends_with(o.model, ".onnx")) {
    onnx::ImportOptions io;
    g = onnx::import_onnx(o.model, io);
  } else {
    fail(ErrorCategory::InvalidArgument, "bench: '{}' is not a .plan or .onnx file, nor 'litevilnet'", o.model);
  }
  compiler::CompileOptions co;
  co.fp16 = o.fp16;
  co.backend = o.backend == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu;
  if (co.backend == plan::Backend::Cpu) co.layout = compiler::LayoutPolicy::Plain;
  return compiler::compile(g, co).plan;
}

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

std::string shape_of(const plan::Plan& p, const plan::Kernel& k) {
  return k.outputs.empty() ? "" : shape_str(p.bindings[k.outputs[0]].shape);
}

std::string hex(uint64_t h) { return fmt::format("{:016x}", h); }

}  // namespace

LatencyStats latency_stats(std::vector<double> s) {
  LatencyStats r;
  if (s.empty()) return r;
  std::sort(s.begin(), s.end());
  auto pct = [&](double q) {
    const size_t i = size_t(std::ceil(q * double(s.size()))) - 1;
    return s[std::min(i, s.size() - 1)];
  };
  r.min = s.front();
  r.max = s.back();
  r.median = s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
  r.mean = std::accumulate(s.begin(), s.end(), 0.0) / double(s.size());
  r.p90 = pct(0.90);
  r.p99 = pct(0.99);
  double v = 0;
  for (double x : s) v += (x - r.mean) * (x - r.mean);
  r.sd = s.size() > 1 ? std::sqrt(v / double(s.size() - 1)) : 0;
  return r;
}

double measure_fma_peak(int threads) {
  const auto& f = cpu::cpu_features();
  const bool a512 = cpu::isa_supported(rt::CpuIsa::Avx512), a2 = cpu::isa_supported(rt::CpuIsa::Avx2);
  if (!a512 && !a2) return 0;
  const int lanes = a512 ? 16 : 8, chains = a512 ? 24 : 12;
  (void)f;
  auto loop = [&](int64_t it) { return a512 ? detail::fma_loop_avx512(it) : detail::fma_loop_avx2(it); };
  loop(100000);  // warm up clocks
  const int64_t iters = 4000000;
  double best = 0;
  for (int rep = 0; rep < 3; ++rep) {
    std::vector<std::thread> ts;
    volatile float sink = 0;
    const auto t0 = Clock::now();
    for (int t = 1; t < threads; ++t) ts.emplace_back([&] { sink = sink + loop(iters); });
    sink = sink + loop(iters);
    for (auto& t : ts) t.join();
    const double s = ms_since(t0) / 1e3;
    best = std::max(best, double(threads) * double(iters) * chains * lanes * 2.0 / s / 1e9);
  }
  return best;
}

BenchResult run_bench(const BenchOptions& o) {
  if (o.iterations < 1 || o.repeats < 1 || o.warmup < 0)
    fail(ErrorCategory::InvalidArgument, "bench: iterations ({}) and repeats ({}) must be >= 1, warmup ({}) >= 0", o.iterations, o.repeats, o.warmup);
  BenchResult r;
  r.model = o.model;
  plan::Plan p = make_plan(o, r.plan_file);
  rt::EngineOptions eo;
  eo.backend = o.backend;
  eo.threads = o.threads;
  eo.cpu.isa = o.isa;
  eo.cpu.bf16 = o.bf16;
  eo.cpu.fuse = o.fuse;
  eo.fallback = o.fallback;
  // Device backends record timestamp queries into their command buffers only when the engine is
  // created with profiling on; --profile asks for that (timed runs then carry the queries too).
  eo.profile = o.profile;
  const auto t_create = Clock::now();
  auto engine = rt::Engine::create(std::move(p), eo);
  r.engine_create_ms = ms_since(t_create);
  const plan::Plan& pl = engine->plan();
  auto ctx = engine->create_context();
  r.backend = engine->primary_backend();
  r.fallback_note = engine->fallback_note();
  r.engine_line = engine->describe();
  r.precision = std::string(pl.fp16 ? "fp16-storage" : "fp32") + (engine->describe().find("+bf16") != std::string::npos ? "+bf16-dot" : "");
  r.threads = engine->options().threads;
  r.isa = rt::to_string(cpu::select_isa(o.isa));
  r.cpu_model = cpu::cpu_features().model;
  r.device = r.backend == "cpu" ? fmt::format("{} ({} hardware threads)", r.cpu_model, cpu::cpu_features().cores) : r.backend;
  r.plan_hash = engine->plan_hash();
  r.kernels = pl.kernels.size();
  r.gmac = engine->total_macs() / 1e9;
  r.end_to_end = o.end_to_end;
  if (!engine->inputs().empty()) {
    const auto& s = engine->inputs()[0].shape;
    if (s.size() == 4) r.shape = {s[2], s[3]};
  }
  if (o.shape.size() == 2 && !r.plan_file.empty() && r.shape != o.shape)
    fail(ErrorCategory::InvalidArgument, "bench: --shape {}x{} given, but plan '{}' is compiled for {}x{}", o.shape[0], o.shape[1], r.plan_file,
         r.shape.empty() ? 0 : r.shape[0], r.shape.empty() ? 0 : r.shape[1]);
  r.arena_bytes = engine->arena_bytes();
  r.weight_bytes = engine->weight_bytes();
  r.plan_weight_bytes = engine->plan_weight_bytes();
  r.context_bytes = engine->context_bytes();

  const std::vector<Tensor> inputs = make_inputs(*engine, o, r.input_source);
  std::vector<Tensor> outs;
  for (const auto& t : engine->outputs()) outs.emplace_back(t.shape);
  auto bind = [&] {
    for (size_t i = 0; i < inputs.size(); ++i) ctx->set_input(engine->inputs()[i].name, rt::ConstTensorView(inputs[i]));
  };
  bind();
  // One inference: model-only (zero-copy inputs, outputs left in the context), or end to end
  // (inputs copied in, outputs copied out to host tensors).
  auto once = [&] {
    if (o.end_to_end)
      for (size_t i = 0; i < inputs.size(); ++i) ctx->copy_input(engine->inputs()[i].name, rt::ConstTensorView(inputs[i]));
    ctx->run();
    if (o.end_to_end)
      for (size_t i = 0; i < outs.size(); ++i) {
        const auto s = ctx->output(engine->outputs()[i].name);
        std::copy(s.begin(), s.end(), outs[i].data.begin());
      }
  };
  const CpuTimes c0 = cpu_times();
  int timed = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    if (o.warmup_ms > 0) {
      const auto t0 = Clock::now();
      while (ms_since(t0) < o.warmup_ms) once();
    } else {
      for (int i = 0; i < o.warmup; ++i) once();
    }
    double sum = 0;
    for (int i = 0; i < o.iterations; ++i) {
      const auto t0 = Clock::now();
      once();
      const double ms = ms_since(t0);
      r.samples_ms.push_back(ms);
      sum += ms;
      ++timed;
    }
    r.fps.push_back(double(o.iterations) * 1e3 / sum);
  }
  const CpuTimes c1 = cpu_times();
  r.cpu_user_ms_per_run = (c1.user_ms - c0.user_ms) / double(timed + (o.warmup_ms > 0 ? 0 : o.warmup * o.repeats));
  r.cpu_sys_ms_per_run = (c1.sys_ms - c0.sys_ms) / double(timed + (o.warmup_ms > 0 ? 0 : o.warmup * o.repeats));
  const LatencyStats fs = latency_stats(r.fps);
  r.fps_mean = fs.mean;
  r.fps_sd = fs.sd;
  r.latency_ms = latency_stats(r.samples_ms);
  r.gmacs_per_s = r.gmac / (r.latency_ms.median / 1e3);

  // Profiled runs: per-kernel times and the transfer split.
  if (o.profile || !o.trace_file.empty() || true) {
    ctx->set_profiling(true);
    const int n = o.profile ? std::max(5, std::min(o.iterations, 20)) : 3;
    std::vector<double> kern(pl.kernels.size(), 0.0);
    double total = 0, inc = 0, outc = 0, up = 0, down = 0;
    for (int i = 0; i < n; ++i) {
      once();
      const auto& pr = ctx->profile();
      for (size_t k = 0; k < kern.size(); ++k) kern[k] += double(pr.kernels[k].end_ns - pr.kernels[k].start_ns) / 1e6;
      total += double(pr.run_total_ns) / 1e6;
      inc += double(pr.input_copy_ns) / 1e6;
      outc += double(pr.output_copy_ns) / 1e6;
      up += double(pr.upload_ns) / 1e6;
      down += double(pr.download_ns) / 1e6;
    }
    r.input_copy_ms = inc / n;
    r.output_copy_ms = outc / n;
    r.upload_ms = up / n;
    r.download_ms = down / n;
    r.profile_total_ms = total / n;
    for (size_t k = 0; k < kern.size(); ++k) {
      KernelProfile kp;
      kp.index = uint32_t(k);
      kp.name = pl.kernels[k].name;
      kp.kind = plan::kernel_kind_name(pl.kernels[k].kind);
      kp.shape = shape_of(pl, pl.kernels[k]);
      kp.backend = engine->backend_names()[engine->kernel_backend()[k]];
      kp.ms = kern[k] / n;
      kp.macs = pl.kernels[k].macs;
      kp.gmacs_per_s = kp.ms > 0 ? kp.macs / 1e9 / (kp.ms / 1e3) : 0;
      r.profile_kernel_sum_ms += kp.ms;
      r.profile.push_back(kp);
    }
    for (auto& kp : r.profile) kp.percent = r.profile_total_ms > 0 ? 100.0 * kp.ms / r.profile_total_ms : 0;
    if (!o.trace_file.empty()) {
      // Chrome trace event format (also read by Perfetto): one complete event per kernel of the last run.
      nlohmann::json ev = nlohmann::json::array();
      const auto& pr = ctx->profile();
      ev.push_back({{"name", "process_name"}, {"ph", "M"}, {"pid", 1}, {"args", {{"name", "vilrt " + r.backend}}}});
      ev.push_back({{"name", "run"}, {"ph", "X"}, {"pid", 1}, {"tid", 1}, {"ts", 0.0}, {"dur", double(pr.run_total_ns) / 1e3}, {"cat", "run"}});
      for (size_t k = 0; k < pl.kernels.size(); ++k)
        ev.push_back({{"name", pl.kernels[k].name},
                      {"cat", plan::kernel_kind_name(pl.kernels[k].kind)},
                      {"ph", "X"},
                      {"pid", 1},
                      {"tid", 2 + int(pr.kernels[k].backend)},
                      {"ts", double(pr.kernels[k].start_ns) / 1e3},
                      {"dur", double(pr.kernels[k].end_ns - pr.kernels[k].start_ns) / 1e3},
                      {"args", {{"kind", plan::kernel_kind_name(pl.kernels[k].kind)}, {"shape", shape_of(pl, pl.kernels[k])},
                                {"gmac", pl.kernels[k].macs / 1e9}, {"index", k}}}});
      std::ofstream f(o.trace_file);
      if (!f) fail(ErrorCategory::Io, "cannot write trace file '{}'", o.trace_file.string());
      f << nlohmann::json{{"traceEvents", ev}, {"displayTimeUnit", "ms"}}.dump(1) << "\n";
    }
    ctx->set_profiling(false);
  }
  if (!o.profile) r.profile.clear();

  for (const auto& t : engine->outputs()) {
    const auto s = ctx->output(t.name);
    BenchResult::OutputSummary os{t.name, shape_str(t.shape), INFINITY, -INFINITY, 0};
    double sum = 0;
    for (float v : s) { os.min = std::min(os.min, double(v)); os.max = std::max(os.max, double(v)); sum += v; }
    os.mean = sum / double(s.size());
    r.outputs.push_back(os);
    if (!o.save_outputs_dir.empty()) {
      std::filesystem::create_directories(o.save_outputs_dir);
      save_raw_f32(o.save_outputs_dir / (t.name + ".f32"), Tensor(t.shape, std::vector<float>(s.begin(), s.end())));
    }
  }
  if (o.measure_peak && r.backend == "cpu") {
    r.peak_gflops = measure_fma_peak(r.threads);
    r.peak_fraction = r.peak_gflops > 0 ? 2.0 * r.gmacs_per_s / r.peak_gflops : 0;
  }
  r.peak_rss_bytes = peak_rss();
  return r;
}

std::string format_results(const BenchResult& r) {
  std::string s;
  auto line = [&](const std::string& l) { s += l + "\n"; };
  const double mib = 1048576.0;
  line("=== vilrt bench ===");
  line(fmt::format("model      : {}{}", r.model, r.plan_file.empty() ? " (compiled in-process)" : ""));
  line(fmt::format("plan       : {} kernels, {:.3f} GMAC/inference, hash {}", r.kernels, r.gmac, hex(r.plan_hash)));
  line(fmt::format("backend    : {} on {}, isa {}, {} thread(s), precision {}", r.backend, r.device, r.isa, r.threads, r.precision));
  if (!r.fallback_note.empty()) line("fallback   : " + r.fallback_note);
  line(fmt::format("engine     : created in {:.1f} ms (verify, hash, backend prepare; plan file read not included)", r.engine_create_ms));
  line(fmt::format("shape      : {}x{}  inputs: {}  timing: {}", r.shape.size() == 2 ? r.shape[0] : 0, r.shape.size() == 2 ? r.shape[1] : 0,
                   r.input_source, r.end_to_end ? "end to end (input/output copies included)" : "model only (transfers excluded)"));
  std::string per;
  for (double f : r.fps) per += fmt::format("{}{:.2f}", per.empty() ? "" : ", ", f);
  line(fmt::format("FPS        : {:.2f} ± {:.2f} (mean ± SD over {} repeats: {})", r.fps_mean, r.fps_sd, r.fps.size(), per));
  const auto& l = r.latency_ms;
  line(fmt::format("latency ms : min {:.2f}  median {:.2f}  mean {:.2f}  p90 {:.2f}  p99 {:.2f}  max {:.2f}  (n={})", l.min, l.median, l.mean,
                   l.p90, l.p99, l.max, r.samples_ms.size()));
  line(fmt::format("CPU time   : {:.1f} ms user + {:.1f} ms sys per inference", r.cpu_user_ms_per_run, r.cpu_sys_ms_per_run));
  line(fmt::format("transfers  : input copy {:.3f} ms, upload {:.3f} ms, download {:.3f} ms, output copy {:.3f} ms (apart from compute)",
                   r.input_copy_ms, r.upload_ms, r.download_ms, r.output_copy_ms));
  if (r.peak_gflops > 0)
    line(fmt::format("throughput : {:.1f} GMAC/s = {:.1f} GFLOP/s, {:.1f}% of the measured FMA peak {:.1f} GFLOP/s", r.gmacs_per_s, 2 * r.gmacs_per_s,
                     100 * r.peak_fraction, r.peak_gflops));
  else
    line(fmt::format("throughput : {:.1f} GMAC/s = {:.1f} GFLOP/s", r.gmacs_per_s, 2 * r.gmacs_per_s));
  line(fmt::format("memory     : arena {:.1f} MiB, weights {:.1f} MiB (plan {:.1f} MiB), per context {:.1f} MiB, peak RSS {:.1f} MiB",
                   r.arena_bytes / mib, r.weight_bytes / mib, r.plan_weight_bytes / mib, r.context_bytes / mib, r.peak_rss_bytes / mib));
  for (const auto& o : r.outputs) line(fmt::format("output     : {} {} min {:.4f} max {:.4f} mean {:.4f}", o.name, o.shape, o.min, o.max, o.mean));
  if (!r.profile.empty()) {
    line(fmt::format("--- per-kernel profile (mean of profiled runs; kernels sum {:.2f} ms of {:.2f} ms total = {:.1f}%) ---", r.profile_kernel_sum_ms,
                     r.profile_total_ms, r.profile_total_ms > 0 ? 100 * r.profile_kernel_sum_ms / r.profile_total_ms : 0));
    line(fmt::format("{:>4} {:<44} {:<20} {:<18} {:>8} {:>6} {:>8}", "#", "name", "kind", "shape", "ms", "%", "GMAC/s"));
    for (const auto& k : r.profile)
      line(fmt::format("{:>4} {:<44.44} {:<20} {:<18} {:>8.3f} {:>6.2f} {:>8.1f}", k.index, k.name, k.kind, k.shape, k.ms, k.percent, k.gmacs_per_s));
    // by kind
    std::map<std::string, std::pair<double, double>> by;
    for (const auto& k : r.profile) { by[k.kind].first += k.ms; by[k.kind].second += k.macs; }
    std::vector<std::pair<std::string, std::pair<double, double>>> v(by.begin(), by.end());
    std::sort(v.begin(), v.end(), [](auto& a, auto& b) { return a.second.first > b.second.first; });
    line("--- by kind ---");
    for (const auto& [k, t] : v)
      line(fmt::format("{:<22} {:>8.3f} ms {:>6.2f}% {:>8.1f} GMAC/s", k, t.first, 100 * t.first / std::max(1e-9, r.profile_total_ms),
                       t.first > 0 ? t.second / 1e9 / (t.first / 1e3) : 0.0));
  }
  return s;
}

std::string results_json(const BenchResult& r) {
  nlohmann::json j;
  j["fps_mean"] = r.fps_mean;
  j["fps_sd"] = r.fps_sd;
  j["fps_per_repeat"] = r.fps;
  const auto& l = r.latency_ms;
  j["latency_ms"] = {{"min", l.min}, {"median", l.median}, {"mean", l.mean}, {"p90", l.p90}, {"p99", l.p99}, {"max", l.max}, {"sd", l.sd}};
  j["samples_ms"] = r.samples_ms;
  j["backend"] = r.backend;
  j["precision"] = r.precision;
  j["threads"] = r.threads;
  j["shape"] = r.shape;
  j["machine"] = {{"cpu", r.cpu_model}, {"isa", r.isa}, {"device", r.device}, {"hardware_threads", cpu::cpu_features().cores}};
  j["model"] = r.model;
  j["plan_file"] = r.plan_file;
  j["plan_hash"] = hex(r.plan_hash);
  j["engine_create_ms"] = r.engine_create_ms;
  j["kernels"] = r.kernels;
  j["gmac"] = r.gmac;
  j["end_to_end"] = r.end_to_end;
  j["inputs"] = r.input_source;
  j["cpu_ms_per_inference"] = {{"user", r.cpu_user_ms_per_run}, {"sys", r.cpu_sys_ms_per_run}};
  j["transfer_ms"] = {{"input_copy", r.input_copy_ms}, {"upload", r.upload_ms}, {"download", r.download_ms}, {"output_copy", r.output_copy_ms}};
  j["gmacs_per_s"] = r.gmacs_per_s;
  j["peak_gflops"] = r.peak_gflops;
  j["peak_fraction"] = r.peak_fraction;
  j["memory_bytes"] = {{"arena", r.arena_bytes}, {"weights", r.weight_bytes}, {"plan_weights", r.plan_weight_bytes}, {"per_context", r.context_bytes},
                       {"peak_rss", r.peak_rss_bytes}};
  j["engine"] = r.engine_line;
  if (!r.fallback_note.empty()) j["fallback"] = r.fallback_note;
  nlohmann::json outs = nlohmann::json::array();
  for (const auto& o : r.outputs) outs.push_back({{"name", o.name}, {"shape", o.shape}, {"min", o.min}, {"max", o.max}, {"mean", o.mean}});
  j["outputs"] = outs;
  if (!r.profile.empty()) {
    nlohmann::json pk = nlohmann::json::array();
    for (const auto& k : r.profile)
      pk.push_back({{"index", k.index}, {"name", k.name}, {"kind", k.kind}, {"shape", k.shape}, {"backend", k.backend}, {"ms", k.ms},
                    {"percent", k.percent}, {"gmacs_per_s", k.gmacs_per_s}, {"macs", k.macs}});
    j["profile"] = {{"total_ms", r.profile_total_ms}, {"kernel_sum_ms", r.profile_kernel_sum_ms}, {"kernels", pk}};
  }
  return j.dump(1);
}

int run_bench_cli(const BenchOptions& o) {
  const BenchResult r = run_bench(o);
  fmt::print("{}", format_results(r));
  if (!o.export_json.empty()) {
    std::ofstream f(o.export_json);
    if (!f) fail(ErrorCategory::Io, "cannot write '{}'", o.export_json.string());
    f << results_json(r) << "\n";
  }
  return 0;
}

}  // namespace vilrt::bench
