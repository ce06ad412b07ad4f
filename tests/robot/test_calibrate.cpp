// BF16 calibration (vilrt/api/calibrate.h): the search on a measure given by formula, then the
// built-in LiteViLNet at 64 x 192 on real frames
// (a KITTI object LiDAR scan and an ORFD depth frame). What is checked against what the test measures
// itself: every candidate is reported once, the plan's flags are exactly the kept prefix, the kept
// plan's agreement with the FP32 plan (recounted here through Pipeline + compare_probabilities)
// equals the report's and meets the target unless no candidate is kept, and the switch-on order is by
// sensitivity. On a CPU without AVX-512 BF16 the calibration must refuse (Unsupported), not pretend:
// this test checks whichever of the two this CPU calls for.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/pipeline/metrics.h"
#include "vilrt/vilrt.h"

namespace fs = std::filesystem;
using namespace vilrt;

namespace {

const fs::path kData = VILRT_DATA_DIR;

bool cpu_has_bf16() {
  const auto& f = cpu::cpu_features();
  return f.avx512f && f.avx512bw && f.avx512vl && f.avx512dq && f.avx512bf16;
}

ir::Graph model() {
  models::LiteViLNetOptions mo;
  mo.height = 64;
  mo.width = 192;
  mo.with_aux = false;
  return models::build_litevilnet(mo);
}

std::vector<LoadedFrame> frames() {
  std::vector<LoadedFrame> v;
  FrameFiles k;
  k.rgb = kData / "kitti_object" / "image_2" / "000000.png";
  k.lidar = kData / "kitti_object" / "velodyne" / "000000.bin";
  k.calib = kData / "kitti_object" / "calib" / "000000.txt";
  v.push_back(load_frame(k));
  const fs::path orfd = kData / "orfd" / "y0613_1242";
  FrameFiles o;
  o.rgb = orfd / "image_data" / "1623721492091.png";
  o.depth = orfd / "dense_depth" / "1623721492091.png";
  o.depth_format = DepthFormat::OrfdDense;
  o.calib = orfd / "calib" / "1623721492091.txt";
  v.push_back(load_frame(o));
  return v;
}

struct Plans {
  plan::Plan bf16, reference;
};

// The candidates: every dense conv under 32 output channels per group (what the default rule leaves
// FP32) and the four with the most MACs of the rest, to keep the suite's run count small.
Plans plans() {
  const ir::Graph g = model();
  compiler::CompileOptions o;
  o.bf16 = true;
  o.bf16_all_convs = true;
  Plans p{compiler::compile(g, o).plan, compiler::compile(g).plan};
  std::vector<size_t> wide;
  for (size_t i = 0; i < p.bf16.kernels.size(); ++i) {
    auto& k = p.bf16.kernels[i];
    if (!k.bf16) continue;
    const auto& w = p.bf16.weight_refs[k.operands[1].index].shape;
    if (w[0] / k.conv.groups >= 32) {
      wide.push_back(i);
      k.bf16 = false;
    }
  }
  std::sort(wide.begin(), wide.end(), [&](size_t a, size_t b) { return p.bf16.kernels[a].macs > p.bf16.kernels[b].macs; });
  for (size_t i = 0; i < std::min<size_t>(4, wide.size()); ++i) p.bf16.kernels[wide[i]].bf16 = true;
  return p;
}

std::vector<cv::Mat> probabilities(const plan::Plan& p, const std::vector<LoadedFrame>& fs_) {
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.log_config = false;
  Pipeline pipe(rt::Engine::create(p, eo));
  std::vector<cv::Mat> out;
  for (const auto& f : fs_) out.push_back(pipe.process(f.frame()).prob_input.clone());
  return out;
}

ErrorCategory category_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.category();
  }
  ADD_FAILURE() << "no vilrt::Error thrown";
  return ErrorCategory::Internal;
}

}  // namespace

// The search on a measure given by formula: 10 disagreements with no candidate on, each candidate
// adds its own count, and candidates 3 and 5 together 7 more. 10,000 pixels.
TEST(Bf16Search, OrdersBySensitivityAndKeepsTheLongestPrefixMeetingTheTarget) {
  const std::vector<int64_t> own = {0, 5, 1, 20, 0, 3};
  const std::vector<double> macs = {1e6, 2e6, 3e6, 4e6, 5e6, 6e6};  // candidate 4 before 0 on the tie
  std::vector<std::vector<bool>> asked;
  auto measure = [&](const std::vector<bool>& on) {
    asked.push_back(on);
    uint64_t d = 10;
    for (size_t i = 0; i < on.size(); ++i) d += on[i] ? uint64_t(own[i]) : 0;
    if (on[3] && on[5]) d += 7;
    return d;
  };
  // <= 20 of 10,000 may differ: the prefix 4, 0, 2, 5, 1 (19) is the longest; with 3 it is 46.
  const Bf16Choice c = choose_bf16_prefix(macs, 10000, 0.998, measure);
  EXPECT_EQ(c.order, (std::vector<size_t>{4, 0, 2, 5, 1, 3}));
  EXPECT_EQ(c.flips, own);
  EXPECT_EQ(c.keep, 5u);
  EXPECT_EQ(c.floor, 10u);
  EXPECT_EQ(c.all, 46u);
  EXPECT_EQ(c.kept, 19u);
  // none, all, six alone, prefixes of 3, 4 and 5: each set once
  EXPECT_EQ(c.measured, 11);
  EXPECT_EQ(asked.size(), 11u);
  std::sort(asked.begin(), asked.end());
  EXPECT_EQ(std::adjacent_find(asked.begin(), asked.end()), asked.end());
  // A target the all-on plan meets: nothing measured one by one.
  const Bf16Choice loose = choose_bf16_prefix(macs, 10000, 0.99, measure);
  EXPECT_EQ(loose.keep, 6u);
  EXPECT_EQ(loose.measured, 2);
  EXPECT_EQ(loose.kept, 46u);
  // A target even the floor misses: nothing kept on BF16.
  const Bf16Choice tight = choose_bf16_prefix(macs, 10000, 0.9995, measure);
  EXPECT_EQ(tight.keep, 0u);
  EXPECT_EQ(tight.kept, 10u);
}

TEST(Bf16Calibration, KeepsTheLeastSensitivePrefixThatMeetsTheTarget) {
  const std::vector<LoadedFrame> fr = frames();
  Plans p = plans();
  std::vector<uint32_t> candidates;
  for (uint32_t i = 0; i < p.bf16.kernels.size(); ++i)
    if (p.bf16.kernels[i].bf16) candidates.push_back(i);
  ASSERT_GE(candidates.size(), 6u);
  Bf16CalibrationOptions co;
  co.threads = 2;
  co.target_agreement = 0.9999;
  plan::Plan calibrated = p.bf16;
  if (!cpu_has_bf16()) {
    EXPECT_EQ(category_of([&] { calibrate_bf16(calibrated, p.reference, fr, co); }), ErrorCategory::Unsupported);
    EXPECT_EQ(plan::serialize(calibrated), plan::serialize(p.bf16));  // untouched on failure
    return;
  }
  const Bf16CalibrationReport r = calibrate_bf16(calibrated, p.reference, fr, co);
  SCOPED_TRACE(format_calibration(r));
  EXPECT_EQ(r.frames, 2);
  // The flagged convs this CPU runs on BF16 are the candidates (the 16-channel row-path ones at least).
  ASSERT_GE(r.convs.size(), 1u);
  EXPECT_EQ(int(r.convs.size()) + r.not_bf16_here, int(candidates.size()));
  EXPECT_EQ(r.kept_bf16 + r.kept_fp32, int(r.convs.size()));
  // Every candidate once; the plan's flags are the kept prefix, nothing else flagged.
  std::vector<uint32_t> seen;
  for (size_t i = 0; i < r.convs.size(); ++i) {
    seen.push_back(r.convs[i].kernel);
    EXPECT_EQ(r.convs[i].bf16, int(i) < r.kept_bf16) << r.convs[i].name;
    EXPECT_EQ(calibrated.kernels[r.convs[i].kernel].bf16, r.convs[i].bf16) << r.convs[i].name;
    if (i > 0 && r.agreement_all < r.target) EXPECT_LE(r.convs[i - 1].flips, r.convs[i].flips);
  }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end());
  EXPECT_TRUE(std::includes(candidates.begin(), candidates.end(), seen.begin(), seen.end()));
  int flagged = 0;
  for (const auto& k : calibrated.kernels) flagged += k.bf16;
  EXPECT_EQ(flagged, r.kept_bf16);
  // The kept plan's agreement, recounted here, is the report's.
  const auto ref = probabilities(p.reference, fr), got = probabilities(calibrated, fr);
  uint64_t pixels = 0, differ = 0;
  for (size_t i = 0; i < fr.size(); ++i) {
    const auto c = pipeline::compare_probabilities(got[i], ref[i], 0.5f);
    pixels += c.pixels;
    differ += c.disagreements;
  }
  EXPECT_EQ(pixels, r.pixels);
  EXPECT_DOUBLE_EQ(1.0 - double(differ) / double(pixels), r.agreement_final);
  // Kept convs mean their prefix met the target; a floor that meets it means the result does.
  if (r.kept_bf16 > 0 || r.agreement_floor >= r.target) EXPECT_GE(r.agreement_final, r.target);
  if (r.kept_bf16 == 0) EXPECT_DOUBLE_EQ(r.agreement_final, r.agreement_floor);
  EXPECT_NE(calibrated.metadata.at("bf16_calibration").find("candidate convs on BF16"), std::string::npos);
  // The calibrated plan verifies and round-trips.
  EXPECT_EQ(plan::serialize(plan::deserialize(plan::serialize(calibrated))), plan::serialize(calibrated));

  // A target every plan meets keeps every candidate without measuring them one by one.
  plan::Plan loose = p.bf16;
  co.target_agreement = 1e-9;
  const Bf16CalibrationReport all = calibrate_bf16(loose, p.reference, fr, co);
  EXPECT_EQ(all.kept_bf16, int(r.convs.size()));
  EXPECT_EQ(all.runs, 3);  // reference, floor, all
  EXPECT_DOUBLE_EQ(all.agreement_final, all.agreement_all);
}

TEST(Bf16Calibration, BadInputsAreRefusedByName) {
  const std::vector<LoadedFrame> fr = frames();
  Plans p = plans();
  Bf16CalibrationOptions co;
  co.threads = 2;
  plan::Plan fp32 = p.reference;
  EXPECT_EQ(category_of([&] { calibrate_bf16(fp32, p.reference, fr, co); }), ErrorCategory::InvalidArgument);
  plan::Plan b = p.bf16;
  EXPECT_EQ(category_of([&] { calibrate_bf16(b, p.reference, {}, co); }), ErrorCategory::InvalidArgument);
  plan::Plan none = p.bf16;
  for (auto& k : none.kernels) k.bf16 = false;
  EXPECT_EQ(category_of([&] { calibrate_bf16(none, p.reference, fr, co); }), ErrorCategory::InvalidArgument);
  models::LiteViLNetOptions mo;
  mo.height = 32;
  mo.width = 96;
  mo.with_aux = false;
  const plan::Plan other = compiler::compile(models::build_litevilnet(mo)).plan;
  try {
    calibrate_bf16(b, other, fr, co);
    ADD_FAILURE() << "a reference of another input size was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("reference plan's inputs or outputs"), std::string::npos) << e.what();
  }
  co.target_agreement = 1.5;
  EXPECT_EQ(category_of([&] { calibrate_bf16(b, p.reference, fr, co); }), ErrorCategory::InvalidArgument);
  EXPECT_EQ(plan::serialize(b), plan::serialize(p.bf16));
}
