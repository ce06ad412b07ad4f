// BF16 calibration of a bf16 plan on real frames (vilrt/api/calibrate.h).
#include "vilrt/api/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/pipeline/metrics.h"

namespace vilrt {
namespace {

using Probs = std::vector<cv::Mat>;  // per frame, CV_32F at network resolution

struct Runner {
  const std::vector<LoadedFrame>& frames;
  const Bf16CalibrationOptions& o;
  int runs = 0;

  Probs run(plan::Plan p) {
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = o.threads;
    eo.log_config = false;
    Pipeline pipe(rt::Engine::create(std::move(p), eo), o.pipeline);
    Probs out;
    out.reserve(frames.size());
    Result r;
    for (const auto& f : frames) {
      pipe.process(f.frame(), r);
      out.push_back(r.prob_input.clone());
    }
    ++runs;
    return out;
  }
};

// Pixels whose decision differs from the reference's, over all frames.
uint64_t disagreements_of(const Probs& a, const Probs& ref, float threshold, const std::vector<LoadedFrame>& frames) {
  uint64_t n = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != ref[i].size())
      fail(ErrorCategory::InvalidArgument, "calibration: frame {}: the plan's probability map is {}x{}, the reference's {}x{}",
           frames[i].id, a[i].cols, a[i].rows, ref[i].cols, ref[i].rows);
    n += pipeline::compare_probabilities(a[i], ref[i], threshold).disagreements;
  }
  return n;
}

void check_same_io(const plan::Plan& p, const plan::Plan& ref) {
  auto same = [](const std::vector<plan::IoTensor>& a, const std::vector<plan::IoTensor>& b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
      if (a[i].name != b[i].name || a[i].shape != b[i].shape) return false;
    return true;
  };
  if (!same(p.inputs, ref.inputs) || !same(p.outputs, ref.outputs))
    fail(ErrorCategory::InvalidArgument,
         "calibration: the reference plan's inputs or outputs (names, shapes) differ from the bf16 plan's '{}': compile both "
         "from one model at one input size",
         p.model_name);
}

plan::Plan with_bf16(const plan::Plan& base, const std::vector<Bf16ConvSensitivity>& convs, const std::vector<bool>& on) {
  plan::Plan p = base;
  for (auto& k : p.kernels) k.bf16 = false;
  for (size_t i = 0; i < on.size(); ++i)
    if (on[i]) p.kernels[convs[i].kernel].bf16 = true;
  return p;
}

double agreement(uint64_t differ, uint64_t pixels) { return pixels ? 1.0 - double(differ) / double(pixels) : 1.0; }

}  // namespace

Bf16Choice choose_bf16_prefix(const std::vector<double>& macs, uint64_t pixels, double target, const DisagreementFn& disagreements,
                              const std::function<void(const std::string&)>& log) {
  const size_t n = macs.size();
  Bf16Choice c;
  std::map<std::vector<bool>, uint64_t> seen;  // each set measured once
  auto measure = [&](const std::vector<bool>& on) {
    auto it = seen.find(on);
    if (it != seen.end()) return it->second;
    ++c.measured;
    return seen[on] = disagreements(on);
  };
  auto prefix = [&](size_t k) {
    std::vector<bool> on(n, false);
    for (size_t i = 0; i < k; ++i) on[c.order[i]] = true;
    return on;
  };
  c.flips.assign(n, 0);
  c.order.resize(n);
  for (size_t i = 0; i < n; ++i) c.order[i] = i;
  c.floor = measure(std::vector<bool>(n, false));
  c.all = measure(std::vector<bool>(n, true));
  c.keep = n;
  if (agreement(c.all, pixels) < target) {
    for (size_t i = 0; i < n; ++i) {  // each candidate alone
      std::vector<bool> on(n, false);
      on[i] = true;
      c.flips[i] = int64_t(measure(on)) - int64_t(c.floor);
      if (log) log(fmt::format("  candidate {}/{}: {:+d} decisions", i + 1, n, c.flips[i]));
    }
    std::stable_sort(c.order.begin(), c.order.end(),
                     [&](size_t a, size_t b) { return c.flips[a] != c.flips[b] ? c.flips[a] < c.flips[b] : macs[a] > macs[b]; });
    // The longest prefix that meets the target: prefix(lo) meets it (lo = 0 only if the floor does),
    // prefix(hi) does not.
    size_t lo = 0, hi = n;
    while (hi - lo > 1) {
      const size_t mid = (lo + hi) / 2;
      const double a = agreement(measure(prefix(mid)), pixels);
      if (log) log(fmt::format("  first {} on BF16: {:.4f} %", mid, 100 * a));
      (a >= target ? lo : hi) = mid;
    }
    c.keep = lo;
  }
  c.kept = measure(prefix(c.keep));
  return c;
}

Bf16CalibrationReport calibrate_bf16(plan::Plan& plan, const plan::Plan& reference, const std::vector<LoadedFrame>& frames,
                                     const Bf16CalibrationOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!plan.bf16) fail(ErrorCategory::InvalidArgument, "calibration: plan '{}' has precision {}, not bf16", plan.model_name, plan::precision_name(plan));
  if (!(o.target_agreement > 0 && o.target_agreement <= 1))
    fail(ErrorCategory::InvalidArgument, "calibration: target agreement {} is not in (0, 1]", o.target_agreement);
  if (frames.empty()) fail(ErrorCategory::InvalidArgument, "calibration: no frames");
  check_same_io(plan, reference);
  Bf16CalibrationReport r;
  r.frames = int(frames.size());
  r.target = o.target_agreement;
  int flagged = 0;
  for (const auto& k : plan.kernels) flagged += k.bf16;
  if (flagged == 0)
    fail(ErrorCategory::InvalidArgument, "calibration: plan '{}' allows BF16 on no conv (compile with every dense conv as a candidate)",
         plan.model_name);
  // The candidates: the flagged convs this CPU's kernels run with BF16 dot products (not those on
  // Winograd, fused into a neighbour, or too small for the BF16 GEMM); the others lose the flag.
  std::vector<Bf16ConvSensitivity> convs;
  {
    rt::BackendOptions bo;
    bo.threads = o.threads;  // the runs' own configuration: what fuses may depend on it
    const auto seg = cpu::make_backend()->prepare(plan, 0, uint32_t(plan.kernels.size()), {}, bo);
    for (const auto& ki : cpu::kernel_impls(*seg))
      if (plan.kernels[ki.kernel].bf16 && ki.impl == "conv_gemm_bf16")
        convs.push_back({ki.kernel, plan.kernels[ki.kernel].name, plan.kernels[ki.kernel].macs, 0, false});
  }
  if (convs.empty())
    fail(ErrorCategory::Unsupported,
         "calibration: plan '{}': none of its {} BF16-flagged convs runs BF16 dot products on this CPU ({}): nothing to "
         "measure; calibrate on a CPU with AVX-512 BF16",
         plan.model_name, flagged, cpu::cpu_features().model);
  r.not_bf16_here = flagged - int(convs.size());
  const size_t n = convs.size();

  Runner run{frames, o};
  const Probs ref = run.run(reference);
  for (const auto& m : ref) r.pixels += uint64_t(m.total());
  std::vector<double> macs;
  for (const auto& c : convs) macs.push_back(c.macs);
  auto disagreements = [&](const std::vector<bool>& on) {
    return disagreements_of(run.run(with_bf16(plan, convs, on)), ref, o.threshold, frames);
  };
  const Bf16Choice ch = choose_bf16_prefix(macs, r.pixels, o.target_agreement, disagreements, o.log);

  r.agreement_floor = agreement(ch.floor, r.pixels);
  r.agreement_all = agreement(ch.all, r.pixels);
  r.agreement_final = agreement(ch.kept, r.pixels);
  if (o.log)
    o.log(fmt::format("reference: {} frame(s), {} pixels; no conv on BF16 {:.4f} %, all {} candidates {:.4f} %, kept {:.4f} %", r.frames,
                      r.pixels, 100 * r.agreement_floor, n, 100 * r.agreement_all, 100 * r.agreement_final));
  double macs_all = 0, macs_kept = 0;
  std::vector<bool> on(n, false);
  for (size_t i = 0; i < n; ++i) {
    Bf16ConvSensitivity c = convs[ch.order[i]];
    c.flips = ch.flips[ch.order[i]];
    c.bf16 = on[ch.order[i]] = i < ch.keep;
    macs_all += c.macs;
    if (c.bf16) macs_kept += c.macs;
    r.convs.push_back(std::move(c));
  }
  r.kept_bf16 = int(ch.keep);
  r.kept_fp32 = int(n - ch.keep);
  r.bf16_mac_fraction = macs_all > 0 ? macs_kept / macs_all : 0;
  r.runs = run.runs;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  plan::Plan kept = with_bf16(plan, convs, on);
  kept.metadata["bf16_calibration"] =
      fmt::format("{} frame(s), target {:.4f} %: {} of {} candidate convs on BF16 ({:.1f} % of their MACs); agreement with the "
                  "FP32 reference {:.4f} % (no BF16 {:.4f} %, all BF16 {:.4f} %)",
                  r.frames, 100 * r.target, r.kept_bf16, n, 100 * r.bf16_mac_fraction, 100 * r.agreement_final,
                  100 * r.agreement_floor, 100 * r.agreement_all);
  plan = std::move(kept);
  return r;
}

std::string format_calibration(const Bf16CalibrationReport& r) {
  std::string o = fmt::format(
      "bf16 calibration: {} frame(s), {} pixels per run, {} runs, {:.1f} s\n"
      "  decisions agreeing with the FP32 reference: no conv on BF16 {:.4f} %, all {} candidates {:.4f} %, kept plan {:.4f} % "
      "(target {:.4f} %)\n"
      "  kept on BF16: {} convs ({:.1f} % of the candidates' MACs); back to FP32 dot products: {}; flagged but not run on BF16 "
      "by this CPU's kernels (Winograd, fused, too small): {}\n",
      r.frames, r.pixels, r.runs, r.seconds, 100 * r.agreement_floor, r.convs.size(), 100 * r.agreement_all,
      100 * r.agreement_final, 100 * r.target, r.kept_bf16, 100 * r.bf16_mac_fraction, r.kept_fp32, r.not_bf16_here);
  if (r.agreement_all < r.target) {
    o += "  conv (least sensitive first)                    MMAC  flips  precision\n";
    for (const auto& c : r.convs)
      o += fmt::format("  [{:4}] {:<40} {:7.1f} {:+6d}  {}\n", c.kernel, c.name, c.macs / 1e6, c.flips, c.bf16 ? "bf16" : "fp32");
  }
  return o;
}

}  // namespace vilrt
