// vilrt/api/calibrate.h — BF16 calibration of a bf16 plan on real frames: which convs keep FP32 dot
// products so that the plan's road decisions stay within a bound of an FP32 reference plan's.
//
// Method (per-layer sensitivity, measured on the decision the robot acts on):
//   1. The reference plan (FP32) gives each frame's road decision, p > threshold at network resolution.
//   2. The candidates are the bf16 plan's convs with Kernel::bf16 set (compile with
//      CompileOptions::bf16_all_convs to offer every dense conv) that this CPU's kernels run with BF16
//      dot products (not on Winograd, fused into a neighbour or too small); the other flags are
//      cleared. The floor is the plan with no candidate on BF16 (FP16 storage alone).
//   3. Each candidate alone on BF16: the pixels whose decision differs from the reference, less the
//      floor's count (its sensitivity; it can be negative).
//   4. Candidates are switched on from the least to the most sensitive (ties: more MACs first). The
//      longest prefix whose plan agrees with the reference on >= target of the pixels is kept
//      (bisection on the prefix length, each step one run over all frames); the other candidates get
//      Kernel::bf16 cleared. Agreement is not exactly monotone in the prefix; the kept plan's own
//      agreement is measured and reported.
// Every run uses the CPU backend. The result is recorded in the plan's metadata ("bf16_calibration").
// Ownership: value types; calibrate_bf16 edits the plan it is given, and only on success.
// Thread-safety: no shared state; the frames are read, not written.
// Failure (vilrt::Error): InvalidArgument — the plan is not bf16, it flags no conv, no frames, the
// reference's inputs or outputs differ from the plan's, a bad option; Unsupported — this CPU runs none
// of the flagged convs with BF16 dot products (nothing to measure; needs AVX-512 BF16); whatever
// Engine::create or Pipeline::process throw.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vilrt/api/frame_io.h"
#include "vilrt/api/pipeline.h"
#include "vilrt/plan/plan.h"

namespace vilrt {

struct Bf16CalibrationOptions {
  // Fraction of pixels with the reference's decision, in (0, 1]. Unseen frames flip more pixels than
  // the calibration frames do, so the default sits well above the 99.9 % a plan must hold: calibrated
  // on KITTI object 000000 + 3 ORFD frames (LiteViLNet 384x1248), 99.95 % left the held-out KITTI
  // frame at 99.89 %; 99.985 % kept it at 99.92-99.95 % (ORFD 99.99 %) with 65-77 % of the candidate
  // convs' MACs on BF16 (docs/bench.md).
  double target_agreement = 0.99985;
  float threshold = 0.5f;            // road where p > threshold
  int threads = 0;                   // CPU threads of each run (0 = one per core)
  PipelineOptions pipeline;          // geometry and normalisation, as the robot runs the plan
  std::function<void(const std::string&)> log;  // one line per measured step; may be empty
};

struct Bf16ConvSensitivity {
  uint32_t kernel = 0;   // plan kernel index
  std::string name;
  double macs = 0;
  int64_t flips = 0;     // decisions it alone moves away from the reference, beyond the floor's
  bool bf16 = false;     // kept on BF16
};

struct Bf16CalibrationReport {
  int frames = 0;
  uint64_t pixels = 0;          // per run, all frames
  double target = 0;
  double agreement_floor = 0;   // no candidate on BF16
  double agreement_all = 0;     // every candidate on BF16
  double agreement_final = 0;   // the kept plan
  std::vector<Bf16ConvSensitivity> convs;  // in switch-on order (least sensitive first)
  int kept_bf16 = 0, kept_fp32 = 0;
  int not_bf16_here = 0;         // flagged convs this CPU's kernels do not run on BF16 (Winograd, fused, ...): flag cleared
  double bf16_mac_fraction = 0;  // MACs of the kept BF16 convs over all candidates'
  int runs = 0;                  // plan runs over all frames
  double seconds = 0;
};

// The search alone, over any measure (calibrate_bf16 measures by running plans; tests by formulas):
// disagreements(on) = pixels whose decision differs from the reference with exactly the candidates
// `on` (one flag per candidate) on BF16. Steps 3-4 above: sensitivity of each candidate alone, the
// order, the longest prefix whose agreement 1 - disagreements / pixels meets the target.
struct Bf16Choice {
  std::vector<size_t> order;     // candidate indices, switch-on order
  std::vector<int64_t> flips;    // per candidate (by index): beyond the floor; 0 when not measured
  size_t keep = 0;               // the first `keep` of order stay on BF16
  uint64_t floor = 0, all = 0, kept = 0;  // disagreements with none / all / the kept prefix on
  int measured = 0;              // calls of disagreements (each set measured once)
};
using DisagreementFn = std::function<uint64_t(const std::vector<bool>& on)>;
Bf16Choice choose_bf16_prefix(const std::vector<double>& macs, uint64_t pixels, double target, const DisagreementFn& disagreements,
                              const std::function<void(const std::string&)>& log = {});

Bf16CalibrationReport calibrate_bf16(plan::Plan& plan, const plan::Plan& reference, const std::vector<LoadedFrame>& frames,
                                     const Bf16CalibrationOptions& options = {});

// The report as `vilrt compile --calibrate` prints it: the agreements, then one line per conv.
std::string format_calibration(const Bf16CalibrationReport& r);

}  // namespace vilrt
