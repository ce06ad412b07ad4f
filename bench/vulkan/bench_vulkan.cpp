// bench_vulkan — LiteViLNet through the Vulkan backend: cold start (plan load to first result, with
// an empty or a warm pipeline cache), then N timed runs (median, min, max), optional per-kernel
// timestamps (--profile) or per-kernel submissions (--trace). Prints one result block; timing only
// here, never in tests.
//   bench_vulkan [--height 384] [--width 1248] [--fp16] [--plain] [--runs 5] [--profile] [--trace]
//                [--cache DIR|-] [--cpu]   (--cpu: the CPU backend on the same plan, for ratios)
//                [--check]  also run the reference executor (FP32, slow) and report the logits' max abs
//                           error and the share of pixels with the same road decision at 0.5
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/vulkan/backend.h"

using namespace vilrt;

int main(int argc, char** argv) {
  int64_t H = 384, W = 1248;
  int runs = 5;
  bool fp16 = false, plain = false, profile = false, trace = false, cpu = false, validation = false, check = false;
  std::string cache = "-";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return std::string(i + 1 < argc ? argv[++i] : ""); };
    if (a == "--height") H = std::stoll(next());
    else if (a == "--width") W = std::stoll(next());
    else if (a == "--runs") runs = std::stoi(next());
    else if (a == "--fp16") fp16 = true;
    else if (a == "--plain") plain = true;
    else if (a == "--profile") profile = true;
    else if (a == "--trace") trace = true;
    else if (a == "--cpu") cpu = true;
    else if (a == "--validation") validation = true;
    else if (a == "--check") check = true;
    else if (a == "--cache") cache = next();
    else { std::fprintf(stderr, "unknown argument %s\n", a.c_str()); return 2; }
  }
  rt::VulkanOptions vo;
  vo.pipeline_cache_dir = cache;
  vo.trace = trace;
  vo.validation = validation;
  models::LiteViLNetOptions mo;
  mo.height = H;
  mo.width = W;
  auto g = models::build_litevilnet(mo);
  compiler::CompileOptions co;
  co.fp16 = fp16;
  co.backend = plan::Backend::Vulkan;
  co.layout = plain ? compiler::LayoutPolicy::Plain : compiler::LayoutPolicy::Auto;
  auto plan = compiler::compile(g, co).plan;
  std::map<std::string, Tensor> in;
  uint64_t seed = 1;
  for (const auto& i : g.inputs) {
    Tensor t(i.shape);
    fill_uniform(t, seed++, -2.f, 2.f);
    in[i.name] = std::move(t);
  }
  // device open is not part of the plan's cold start (it is per process): open it first
  if (!cpu) vk::shared_device(vo);
  const auto t0 = std::chrono::steady_clock::now();
  rt::EngineOptions eo;
  eo.backend = cpu ? "cpu" : "vulkan";
  eo.threads = 2;
  eo.profile = profile;
  eo.log_config = false;
  eo.vulkan = vo;
  auto engine = rt::Engine::create(plan, eo);
  auto ctx = engine->create_context();
  for (const auto& [n, t] : in) ctx->set_input(n, rt::ConstTensorView(t));
  const auto t1 = std::chrono::steady_clock::now();
  ctx->run();
  const auto t2 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("%s\n", engine->describe().c_str());
  if (!cpu) {
    for (const auto& ps : engine->prepare_stats())
      std::printf("prepare %s kernels %u..%u: %.1f ms (pipelines %.1f ms, %zu pipelines, cache %s %s)\n", ps.backend.c_str(), ps.first,
                  ps.last, ps.seconds * 1e3, ps.pipeline_seconds * 1e3, ps.pipelines, ps.pipeline_cache.c_str(), ps.cache_file.c_str());
  }
  std::printf("cold start: load+prepare+context %.1f ms, first run %.1f ms, total %.1f ms\n", ms(t0, t1), ms(t1, t2), ms(t0, t2));
  std::vector<double> times;
  rt::RunProfile agg;
  for (int r = 0; r < runs; ++r) {
    const auto a = std::chrono::steady_clock::now();
    ctx->run();
    times.push_back(ms(a, std::chrono::steady_clock::now()));
  }
  std::vector<double> s = times;
  std::sort(s.begin(), s.end());
  if (!s.empty())
    std::printf("runs %d: median %.1f ms (%.3f FPS), min %.1f, max %.1f ms\n", runs, s[s.size() / 2], 1e3 / s[s.size() / 2], s.front(),
                s.back());
  if (profile) {
    const auto& pr = ctx->profile();
    std::printf("last run: total %.1f ms, upload %.2f ms, download %.2f ms\n", pr.run_total_ns * 1e-6, pr.upload_ns * 1e-6,
                pr.download_ns * 1e-6);
    std::map<std::string, double> by_kind;
    std::vector<std::pair<double, uint32_t>> top;
    for (uint32_t k = 0; k < pr.kernels.size(); ++k) {
      const double d = (pr.kernels[k].end_ns - pr.kernels[k].start_ns) * 1e-6;
      by_kind[plan::kernel_kind_name(plan.kernels[k].kind)] += d;
      top.emplace_back(d, k);
    }
    std::sort(top.rbegin(), top.rend());
    std::printf("by kind (ms):");
    for (auto& [k, v] : by_kind) std::printf(" %s %.1f", k.c_str(), v);
    std::printf("\ntop kernels:\n");
    for (size_t i = 0; i < std::min<size_t>(15, top.size()); ++i) {
      const auto& kn = plan.kernels[top[i].second];
      std::printf("  %8.2f ms  %-36s %-14s %.1f MMAC  %.1f GFLOP/s\n", top[i].first, kn.name.c_str(), plan::kernel_kind_name(kn.kind),
                  kn.macs * 1e-6, top[i].first > 0 ? 2 * kn.macs / (top[i].first * 1e6) : 0);
    }
  }
  if (check) {
    const auto ref = ref::Executor(g).run(in).at("logits");
    const auto y = ctx->output("logits");
    double mx = 0, lo = 1e30, hi = -1e30;
    size_t same = 0;
    for (size_t i = 0; i < ref.data.size(); ++i) {
      mx = std::max(mx, double(std::fabs(y[i] - ref.data[i])));
      lo = std::min(lo, double(ref.data[i]));
      hi = std::max(hi, double(ref.data[i]));
      same += (y[i] >= 0.f) == (ref.data[i] >= 0.f);
    }
    std::printf("check vs FP32 reference executor: max abs logit error %.5g (reference logits in [%.4g, %.4g]), same road decision %.4f%%\n",
                mx, lo, hi, 100.0 * double(same) / double(ref.data.size()));
  }
  return 0;
}
