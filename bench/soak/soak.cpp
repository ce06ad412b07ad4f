// bench_soak — N inferences of LiteViLNet in one process (default 100,000 on the CPU, 10,000 on
// Vulkan, 96x320), sampled in W windows: RSS (/proc/self/statm), open file descriptors
// (/proc/self/fd) and latency percentiles per window. Prints the RSS slope (least squares over the
// windows after the first, kB per 1,000 inferences, and the total growth) and the p99 drift (last
// window's p99 against the first's). Targets (issue 16): RSS growth < 1 MB, p99 within 10 %.
//   bench_soak --backend cpu [--runs N] [--windows W] [--warmup N] [--height H --width W] [--threads T]
#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/runtime/engine.h"

namespace {

long rss_kb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

int open_fds() {
  int n = 0;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator("/proc/self/fd", ec); !ec && it != std::filesystem::directory_iterator();
       it.increment(ec))
    ++n;
  return n;
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(std::ceil(q * double(v.size()))) - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_soak: N inferences in one process; RSS, fds and latency percentiles over time"};
  std::string backend = "cpu";
  long runs = -1;
  int windows = 20, height = 96, width = 320, threads = 0, warmup = 10;
  app.add_option("--backend", backend, "cpu | vulkan")->check(CLI::IsMember({"cpu", "vulkan"}));
  app.add_option("--runs", runs, "inferences (default 100000 cpu, 10000 vulkan)");
  app.add_option("--windows", windows, "sampling windows")->check(CLI::Range(2, 10000));
  app.add_option("--height", height, "input height");
  app.add_option("--width", width, "input width");
  app.add_option("--threads", threads, "CPU worker threads (0 = all cores)");
  app.add_option("--warmup", warmup, "untimed runs before window 0 (the first Vulkan run compiles lazily)");
  CLI11_PARSE(app, argc, argv);
  if (runs < 0) runs = backend == "cpu" ? 100000 : 10000;
  if (runs < windows) runs = windows;
  try {
    vilrt::models::LiteViLNetOptions mo;
    mo.height = height;
    mo.width = width;
    vilrt::compiler::CompileOptions co;
    co.backend = backend == "vulkan" ? vilrt::plan::Backend::Vulkan : vilrt::plan::Backend::Cpu;
    vilrt::rt::EngineOptions eo;
    eo.backend = backend;
    eo.threads = threads;
    eo.fallback = vilrt::rt::FallbackPolicy::Strict;
    eo.log_config = false;
    auto engine = vilrt::rt::Engine::create(vilrt::compiler::compile(vilrt::models::build_litevilnet(mo), co).plan, eo);
    auto ctx = engine->create_context();
    std::vector<vilrt::Tensor> in;
    uint64_t seed = 7;
    for (const auto& i : engine->inputs()) {
      vilrt::Tensor t(i.shape);
      vilrt::fill_uniform(t, seed++, -1.f, 1.f);
      ctx->set_input(i.name, vilrt::rt::ConstTensorView(t));
      in.push_back(std::move(t));
    }
    fmt::print("soak      {} at {}x{}, {} inferences in {} windows; {}\n", backend, height, width, runs, windows, engine->describe());
    for (int i = 0; i < warmup; ++i) ctx->run();
    fmt::print("{:>6} {:>9} {:>10} {:>5} {:>9} {:>9} {:>9}\n", "window", "runs", "rss_kB", "fds", "p50_ms", "p99_ms", "max_ms");
    const long per = runs / windows;
    std::vector<double> wx, wrss, p99;
    long done = 0;
    const auto t_start = std::chrono::steady_clock::now();
    for (int w = 0; w < windows; ++w) {
      std::vector<double> lat;
      lat.reserve(size_t(per));
      for (long i = 0; i < per; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        ctx->run();
        lat.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      done += per;
      const long rss = rss_kb();
      const int fds = open_fds();
      p99.push_back(pct(lat, 0.99));
      if (w > 0) {  // the first window holds the allocator's and the driver's warm-up
        wx.push_back(double(done));
        wrss.push_back(double(rss));
      }
      fmt::print("{:>6} {:>9} {:>10} {:>5} {:>9.3f} {:>9.3f} {:>9.3f}\n", w, done, rss, fds, pct(lat, 0.5), p99.back(),
                 *std::max_element(lat.begin(), lat.end()));
      std::fflush(stdout);
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    // least-squares slope of RSS over the windows after the first
    double mx = 0, my = 0;
    for (size_t i = 0; i < wx.size(); ++i) { mx += wx[i]; my += wrss[i]; }
    mx /= double(wx.size());
    my /= double(wx.size());
    double sxy = 0, sxx = 0;
    for (size_t i = 0; i < wx.size(); ++i) { sxy += (wx[i] - mx) * (wrss[i] - my); sxx += (wx[i] - mx) * (wx[i] - mx); }
    const double slope = sxx > 0 ? sxy / sxx : 0;  // kB per inference
    const double growth = wrss.empty() ? 0 : wrss.back() - wrss.front();
    const double drift = p99.front() > 0 ? 100.0 * (p99.back() - p99.front()) / p99.front() : 0;
    fmt::print("RSS slope {:+.3f} kB per 1000 inferences (windows 1..{}), growth {:+.0f} kB from window 1 to {}\n", slope * 1000,
               windows - 1, growth, windows - 1);
    fmt::print("p99 drift {:+.1f} % (window 0 {:.3f} ms -> window {} {:.3f} ms)\n", drift, p99.front(), windows - 1, p99.back());
    fmt::print("run       {} inferences in {:.1f} s ({:.1f} per s)\n", done, secs, double(done) / secs);
    return 0;
  } catch (const vilrt::Error& e) {
    fmt::print(stderr, "bench_soak: {}\n", e.what());
    return 2;
  }
}
