// `vilrt bench`'s report: what ran, FPS (mean ± SD over repeats), latency percentiles, transfers,
// throughput against the measured FMA peak, memory, outputs and the per-kernel profile.
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <vector>

#include "vilrt/harness/bench.h"

namespace vilrt::bench {

std::string format_results(const BenchResult& r) {
  std::string s;
  auto line = [&](const std::string& l) { s += l + "\n"; };
  const double mib = 1048576.0;
  line("=== vilrt bench ===");
  line(fmt::format("model      : {}{}", r.model, r.plan_file.empty() ? " (compiled in-process)" : ""));
  line(fmt::format("plan       : {} kernels, {:.3f} GMAC/inference, hash {}", r.kernels, r.gmac, fmt::format("{:016x}", r.plan_hash)));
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
    const bool eff = r.profile_total_ms_1thread > 0;
    if (eff)
      line(fmt::format("parallel   : the whole run {:.2f} ms on 1 thread vs {:.2f} ms on {} = {:.2f}x speed-up, {:.0f}% efficiency "
                       "(alternating profiled runs)",
                       r.profile_total_ms_1thread, r.profile_total_ms, r.threads, r.profile_total_ms_1thread / std::max(1e-9, r.profile_total_ms),
                       100 * r.profile_total_ms_1thread / std::max(1e-9, r.threads * r.profile_total_ms)));
    line(fmt::format("{:>4} {:<44} {:<20} {:<18} {:>8} {:>6} {:>8} {:<16}{}", "#", "name", "kind", "shape", "ms", "%", "GMAC/s", " impl",
                     eff ? fmt::format(" {:>8} {:>5}", "ms@1t", "eff%") : ""));
    for (const auto& k : r.profile)
      line(fmt::format("{:>4} {:<44.44} {:<20} {:<18} {:>8.3f} {:>6.2f} {:>8.1f} {:<16}{}", k.index, k.name, k.kind, k.shape, k.ms, k.percent,
                       k.gmacs_per_s, " " + k.impl, eff ? fmt::format(" {:>8.3f} {:>5.0f}", k.ms_1thread, 100 * k.efficiency) : ""));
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

}  // namespace vilrt::bench
