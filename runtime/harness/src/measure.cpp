// `vilrt bench`'s measurement: prepare the engine, bind inputs, warm up, time the repeats, profile,
// summarise the outputs. One function per phase, called in order by run_bench.
#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>

#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/harness/bench.h"

namespace vilrt::bench {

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

std::string shape_of(const plan::Plan& p, const plan::Kernel& k) {
  return k.outputs.empty() ? "" : shape_str(p.bindings[k.outputs[0]].shape);
}

// The engine and one context, and what they say about themselves.
struct Session {
  std::shared_ptr<const rt::Engine> engine;
  std::unique_ptr<rt::ExecutionContext> ctx;
  std::vector<Tensor> inputs, outputs;
};

Session prepare(plan::Plan p, const BenchOptions& o, BenchResult& r) {
  rt::EngineOptions eo;
  eo.backend = o.backend;
  eo.threads = o.threads;
  eo.cpu.isa = o.isa;
  eo.cpu.bf16 = o.bf16;
  eo.cpu.fuse = o.fuse;
  eo.cpu.winograd = o.winograd;
  eo.huge_pages = o.huge_pages;
  eo.fallback = o.fallback;
  // Device backends record timestamp queries into their command buffers only when the engine is
  // created with profiling on; --profile asks for that (timed runs then carry the queries too).
  eo.profile = o.profile;
  Session s;
  const auto t_create = Clock::now();
  s.engine = rt::Engine::create(std::move(p), eo);
  r.engine_create_ms = ms_since(t_create);
  const rt::Engine& e = *s.engine;
  const plan::Plan& pl = e.plan();
  s.ctx = e.create_context();
  r.backend = e.primary_backend();
  r.fallback_note = e.fallback_note();
  r.engine_line = e.describe();
  r.precision = std::string(pl.fp16 ? "fp16-storage" : "fp32") + (r.engine_line.find("+bf16") != std::string::npos ? "+bf16-dot" : "");
  r.threads = e.options().threads;
  r.isa = rt::to_string(cpu::select_isa(o.isa));
  r.cpu_model = cpu::cpu_features().model;
  r.device = r.backend == "cpu" ? fmt::format("{} ({} hardware threads)", r.cpu_model, cpu::cpu_features().cores) : r.backend;
  r.plan_hash = e.plan_hash();
  r.kernels = pl.kernels.size();
  r.gmac = e.total_macs() / 1e9;
  r.end_to_end = o.end_to_end;
  if (!e.inputs().empty()) {
    const auto& sh = e.inputs()[0].shape;
    if (sh.size() == 4) r.shape = {sh[2], sh[3]};
  }
  r.arena_bytes = e.arena_bytes();
  r.weight_bytes = e.weight_bytes();
  r.plan_weight_bytes = e.plan_weight_bytes();
  r.context_bytes = e.context_bytes();
  return s;
}

// Inputs from NAME.f32 files, or seeded uniform noise (never zeros); bound zero-copy.
void bind_inputs(Session& s, const BenchOptions& o, BenchResult& r) {
  uint64_t seed = o.seed;
  for (const auto& in : s.engine->inputs()) {
    if (!o.inputs_dir.empty()) {
      s.inputs.push_back(load_raw_f32(o.inputs_dir / (in.name + ".f32"), in.shape));
      r.input_source = "files in " + o.inputs_dir.string();
    } else {
      Tensor t(in.shape);
      fill_uniform(t, seed++, -1.f, 1.f);
      s.inputs.push_back(std::move(t));
      r.input_source = fmt::format("seeded uniform [-1, 1) (seed {})", o.seed);
    }
  }
  for (const auto& t : s.engine->outputs()) s.outputs.emplace_back(t.shape);
  for (size_t i = 0; i < s.inputs.size(); ++i) s.ctx->set_input(s.engine->inputs()[i].name, rt::ConstTensorView(s.inputs[i]));
}

// One inference: model-only (zero-copy inputs, outputs left in the context), or with the copies
// (inputs copied in, outputs copied out to host tensors).
void run_once(Session& s, bool with_copies) {
  const rt::Engine& e = *s.engine;
  if (with_copies)
    for (size_t i = 0; i < s.inputs.size(); ++i) s.ctx->copy_input(e.inputs()[i].name, rt::ConstTensorView(s.inputs[i]));
  s.ctx->run();
  if (with_copies)
    for (size_t i = 0; i < s.outputs.size(); ++i) {
      const auto out = s.ctx->output(e.outputs()[i].name);
      std::copy(out.begin(), out.end(), s.outputs[i].data.begin());
    }
}

// The protocol: per repeat, warm up, then `iterations` runs each timed on its own.
void time_repeats(Session& s, const BenchOptions& o, BenchResult& r) {
  const CpuTimes c0 = cpu_times();
  int runs = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    if (o.warmup_ms > 0) {
      const auto t0 = Clock::now();
      while (ms_since(t0) < o.warmup_ms) { run_once(s, o.end_to_end); ++runs; }
    } else {
      for (int i = 0; i < o.warmup; ++i) { run_once(s, o.end_to_end); ++runs; }
    }
    double sum = 0;
    for (int i = 0; i < o.iterations; ++i) {
      const auto t0 = Clock::now();
      run_once(s, o.end_to_end);
      const double ms = ms_since(t0);
      r.samples_ms.push_back(ms);
      sum += ms;
      ++runs;
    }
    r.fps.push_back(double(o.iterations) * 1e3 / sum);
  }
  const CpuTimes c1 = cpu_times();
  r.cpu_user_ms_per_run = (c1.user_ms - c0.user_ms) / double(runs);
  r.cpu_sys_ms_per_run = (c1.sys_ms - c0.sys_ms) / double(runs);
  const LatencyStats fs = latency_stats(r.fps);
  r.fps_mean = fs.mean;
  r.fps_sd = fs.sd;
  r.latency_ms = latency_stats(r.samples_ms);
  r.gmacs_per_s = r.gmac / (r.latency_ms.median / 1e3);
}

// Profiled runs, apart from the timed ones: the transfer split always, per-kernel times with
// --profile, and the trace of the last run with --trace.
// What the CPU backend runs for each kernel of the engine's CPU segments: the segments prepared
// again with the engine's options (only for --profile; kernel_impls needs a CPU segment object).
std::vector<std::string> cpu_impls(const rt::Engine& e) {
  std::vector<std::string> v(e.plan().kernels.size());
  rt::BackendOptions bo;
  bo.threads = e.options().threads;
  bo.cpu = e.options().cpu;
  const auto be = cpu::make_backend();
  for (const auto& sg : e.segments()) {
    if (e.backend_names()[sg.backend] != "cpu") continue;
    const auto seg = be->prepare(e.plan(), sg.first, sg.last, sg.io, bo);
    for (const auto& ki : cpu::kernel_impls(*seg)) v[ki.kernel] = ki.impl;
  }
  return v;
}

// With --profile on a multi-threaded CPU engine: a 1-thread engine of the same plan, profiled in
// alternation with the N-thread one, for each kernel's parallel efficiency.
struct OneThread {
  std::shared_ptr<const rt::Engine> engine;
  std::unique_ptr<rt::ExecutionContext> ctx;
};
OneThread one_thread_engine(const Session& s, const BenchOptions& o, const BenchResult& r) {
  OneThread t;
  if (!o.profile || r.threads <= 1 || r.backend != "cpu" || o.end_to_end) return t;
  rt::EngineOptions eo = s.engine->options();
  eo.threads = 1;
  eo.profile = true;
  eo.log_config = false;
  t.engine = rt::Engine::create(s.engine->plan(), eo);
  t.ctx = t.engine->create_context();
  for (size_t i = 0; i < s.inputs.size(); ++i) t.ctx->set_input(t.engine->inputs()[i].name, rt::ConstTensorView(s.inputs[i]));
  t.ctx->set_profiling(true);
  return t;
}

void profile_runs(Session& s, const BenchOptions& o, BenchResult& r) {
  const rt::Engine& e = *s.engine;
  const plan::Plan& pl = e.plan();
  OneThread one = one_thread_engine(s, o, r);
  s.ctx->set_profiling(true);
  const int n = o.profile ? std::max(5, std::min(o.iterations, 20)) : 3;
  std::vector<double> kern(pl.kernels.size(), 0.0), kern1(pl.kernels.size(), 0.0);
  double total = 0, total1 = 0, inc = 0, outc = 0, up = 0, down = 0;
  for (int i = 0; i < n; ++i) {
    if (one.ctx) {  // alternating rounds: 1 thread, then N threads
      one.ctx->run();
      const auto& p1 = one.ctx->profile();
      for (size_t k = 0; k < kern1.size(); ++k) kern1[k] += double(p1.kernels[k].end_ns - p1.kernels[k].start_ns) / 1e6;
      total1 += double(p1.run_total_ns) / 1e6;
    }
    run_once(s, o.end_to_end);
    const auto& pr = s.ctx->profile();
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
  if (one.ctx) r.profile_total_ms_1thread = total1 / n;
  if (o.profile) {
    const std::vector<std::string> impls = cpu_impls(e);
    for (size_t k = 0; k < kern.size(); ++k) {
      KernelProfile kp;
      kp.index = uint32_t(k);
      kp.name = pl.kernels[k].name;
      kp.kind = plan::kernel_kind_name(pl.kernels[k].kind);
      kp.shape = shape_of(pl, pl.kernels[k]);
      kp.backend = e.backend_names()[e.kernel_backend()[k]];
      kp.ms = kern[k] / n;
      kp.macs = pl.kernels[k].macs;
      kp.gmacs_per_s = kp.ms > 0 ? kp.macs / 1e9 / (kp.ms / 1e3) : 0;
      kp.impl = impls[k];
      if (one.ctx) {
        kp.ms_1thread = kern1[k] / n;
        kp.efficiency = kp.ms > 0 ? kp.ms_1thread / (double(r.threads) * kp.ms) : 0;
      }
      r.profile_kernel_sum_ms += kp.ms;
      r.profile.push_back(kp);
    }
    for (auto& kp : r.profile) kp.percent = r.profile_total_ms > 0 ? 100.0 * kp.ms / r.profile_total_ms : 0;
  }
  if (!o.trace_file.empty()) {
    std::ofstream f(o.trace_file);
    if (!f) fail(ErrorCategory::Io, "cannot write trace file '{}'", o.trace_file.string());
    f << trace_json(pl, s.ctx->profile(), r.backend) << "\n";
  }
  s.ctx->set_profiling(false);
}

// Range and mean of every output of the last run; NAME.f32 files with --save-outputs.
void summarize_outputs(Session& s, const BenchOptions& o, BenchResult& r) {
  for (const auto& t : s.engine->outputs()) {
    const auto out = s.ctx->output(t.name);
    BenchResult::OutputSummary os{t.name, shape_str(t.shape), INFINITY, -INFINITY, 0};
    double sum = 0;
    for (float v : out) { os.min = std::min(os.min, double(v)); os.max = std::max(os.max, double(v)); sum += v; }
    os.mean = sum / double(out.size());
    r.outputs.push_back(os);
    if (!o.save_outputs_dir.empty()) {
      std::filesystem::create_directories(o.save_outputs_dir);
      save_raw_f32(o.save_outputs_dir / (t.name + ".f32"), Tensor(t.shape, std::vector<float>(out.begin(), out.end())));
    }
  }
}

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

BenchResult run_bench(plan::Plan p, const BenchOptions& o) {
  if (o.iterations < 1 || o.repeats < 1 || o.warmup < 0)
    fail(ErrorCategory::InvalidArgument, "bench: iterations ({}) and repeats ({}) must be >= 1, warmup ({}) >= 0", o.iterations, o.repeats, o.warmup);
  BenchResult r;
  r.model = o.model;
  r.plan_file = o.plan_file;
  Session s = prepare(std::move(p), o, r);
  bind_inputs(s, o, r);
  time_repeats(s, o, r);
  profile_runs(s, o, r);
  summarize_outputs(s, o, r);
  if (o.measure_peak && r.backend == "cpu") {
    r.peak_gflops = measure_fma_peak(r.threads);
    r.peak_fraction = r.peak_gflops > 0 ? 2.0 * r.gmacs_per_s / r.peak_gflops : 0;
  }
  r.peak_rss_bytes = peak_rss();
  return r;
}

}  // namespace vilrt::bench
