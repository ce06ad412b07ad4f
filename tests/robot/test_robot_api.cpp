// The embedding API: Pipeline on the real KITTI scans and ORFD depth frames, checked against the
// pipeline/ library's one-shot functions (rgb_to_tensor, compute_adi + adi_to_tensor,
// depth3_to_tensor, sigmoid/road_mask/confidence_heatmap, path, pure pursuit) and against the
// engine run directly; engines from file and memory; the eval driver on hand-made datasets whose
// metrics are computed by hand in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "vilrt/compiler/compile.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/postprocess.h"
#include "vilrt/vilrt.h"

namespace fs = std::filesystem;
using namespace vilrt;
namespace pl = vilrt::pipeline;

namespace {

const fs::path kData = VILRT_DATA_DIR;
const fs::path kObj = kData / "kitti_object";
const fs::path kOrfd = kData / "orfd" / "y0613_1242";
constexpr int kH = 96, kW = 320;

// The built-in LiteViLNet (seeded weights) at 96 x 320, compiled once for the suite.
std::shared_ptr<const rt::Engine> engine() {
  static const std::shared_ptr<const rt::Engine> e = [] {
    models::LiteViLNetOptions mo;
    mo.height = kH;
    mo.width = kW;
    mo.with_aux = false;
    const auto r = compiler::compile(models::build_litevilnet(mo));
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = 2;
    eo.profile = true;
    eo.log_config = false;
    return rt::Engine::create(r.plan, eo);
  }();
  return e;
}

double max_abs_diff(std::span<const float> a, std::span<const float> b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, double(std::abs(a[i] - b[i])));
  return m;
}

bool mats_equal(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return cv::norm(a, b, cv::NORM_INF) == 0;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::path(VILRT_BINARY_DIR) / "testdata" / "robot" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

LoadedFrame kitti_scan(const std::string& id) {
  FrameFiles f;
  f.rgb = kObj / "image_2" / (id + ".png");
  f.lidar = kObj / "velodyne" / (id + ".bin");
  f.calib = kObj / "calib" / (id + ".txt");
  return load_frame(f);
}

LoadedFrame orfd_frame(const std::string& ts) {
  FrameFiles f;
  f.rgb = kOrfd / "image_data" / (ts + ".png");
  f.depth = kOrfd / "dense_depth" / (ts + ".png");
  f.depth_format = DepthFormat::OrfdDense;
  f.calib = kOrfd / "calib" / (ts + ".txt");
  return load_frame(f);
}

}  // namespace

TEST(RobotPipeline, KittiScanMatchesPipelineLibraryAndEngine) {
  Pipeline pipe(engine());
  const LoadedFrame lf = kitti_scan("000001");
  ASSERT_TRUE(lf.lidar);
  ASSERT_EQ(lf.points.size(), 120268u);
  const Result r = pipe.process(lf.frame());
  EXPECT_EQ(r.geometry, GeometryKind::Adi);
  EXPECT_EQ(r.camera_size, cv::Size(1242, 375));
  EXPECT_EQ(r.input_size, cv::Size(kW, kH));

  // Normalisation: the built-in model records ImageNet for rgb and nothing for geo -> ADI uses
  // the pipeline default (ImageNet).
  EXPECT_EQ(pipe.rgb_norm().mean, pl::ChannelNormalization::imagenet().mean);
  EXPECT_EQ(pipe.geo_norm(GeometryKind::Adi).stddev, pl::ChannelNormalization::imagenet().stddev);
  EXPECT_EQ(pipe.geo_norm(GeometryKind::Depth3).stddev, pl::ChannelNormalization::identity().stddev);

  // Network inputs vs the one-shot library functions.
  const pl::PlanarTensor rgb = pl::rgb_to_tensor(lf.bgr, {kW, kH});
  const cv::Mat adi = pl::compute_adi(lf.points, *lf.kitti_calib, lf.bgr.size());
  const pl::PlanarTensor geo = pl::adi_to_tensor(adi, {kW, kH});
  EXPECT_EQ(max_abs_diff(pipe.last_input("rgb"), rgb.data), 0.0);
  EXPECT_EQ(max_abs_diff(pipe.last_input("geo"), geo.data), 0.0);
  EXPECT_TRUE(mats_equal(pipe.last_adi(), adi));

  // Model output vs an independent context fed the library's tensors.
  auto ctx = engine()->create_context();
  ctx->copy_input("rgb", rt::ConstTensorView(rgb.data.data(), {1, 3, kH, kW}));
  ctx->copy_input("geo", rt::ConstTensorView(geo.data.data(), {1, 3, kH, kW}));
  ctx->run();
  const cv::Mat prob = pl::sigmoid_probabilities(ctx->output("logits"), kH, kW);
  EXPECT_LE(cv::norm(prob, r.prob_input, cv::NORM_INF), 1e-6);

  // Postprocess vs the library on the same network-resolution probability.
  EXPECT_TRUE(mats_equal(r.prob, pl::resize_probability(r.prob_input, r.camera_size)));
  EXPECT_TRUE(mats_equal(r.mask, pl::road_mask(r.prob_input, r.camera_size, 0.5f)));
  EXPECT_TRUE(mats_equal(r.heatmap, pl::confidence_heatmap(r.prob_input, r.camera_size)));
  const pl::CenterPath path = pl::extract_center_path(r.mask);
  ASSERT_EQ(r.path.points.size(), path.points.size());
  for (size_t i = 0; i < path.points.size(); ++i) EXPECT_EQ(r.path.points[i].u, path.points[i].u);
  const auto cmd = pl::pure_pursuit(path, pl::CameraIntrinsics::from_kitti(*lf.kitti_calib));
  EXPECT_EQ(r.command.valid, cmd.valid);
  EXPECT_EQ(r.command.omega, cmd.omega);

  // Latency: measured (profiled engine, CPU backend: no device transfers), consistent.
  const Latency& l = r.latency;
  EXPECT_TRUE(l.transfers_measured);
  EXPECT_GT(l.geometry_ms, 0);
  EXPECT_GT(l.rgb_ms, 0);
  EXPECT_GT(l.model_ms, 0);
  EXPECT_GT(l.postprocess_ms, 0);
  EXPECT_NEAR(l.preprocess_ms, l.geometry_ms + l.rgb_ms, 1e-9);
  EXPECT_GE(l.total_ms + 1e-9, l.preprocess_ms + l.upload_ms + l.model_ms + l.download_ms + l.postprocess_ms);
  EXPECT_GE(l.upload_ms, 0);
  EXPECT_GE(l.download_ms, 0);
}

TEST(RobotPipeline, PathAndCommandOnANonTrivialMask) {
  // Seeded weights put little road above p = 0.5; threshold at the frame's median probability so
  // that about half the pixels are road and the path / pure-pursuit stage has something to do.
  const LoadedFrame lf = kitti_scan("000001");
  Pipeline first(engine());
  const Result r0 = first.process(lf.frame());
  cv::Mat sorted = r0.prob_input.reshape(1, 1).clone();
  cv::sort(sorted, sorted, cv::SORT_ASCENDING);
  PipelineOptions o;
  o.threshold = sorted.at<float>(0, int(sorted.total() / 2));
  ASSERT_GT(o.threshold, 0.f);
  ASSERT_LT(o.threshold, 1.f);
  o.path_options.min_run_px = 3;
  Pipeline pipe(engine(), o);
  const Result r = pipe.process(lf.frame());
  EXPECT_TRUE(mats_equal(r.mask, pl::road_mask(r.prob_input, r.camera_size, o.threshold)));
  const double road = cv::countNonZero(r.mask) / double(r.mask.total());
  EXPECT_GT(road, 0.2);
  EXPECT_LT(road, 0.8);
  const pl::CenterPath path = pl::extract_center_path(r.mask, o.path_options);
  EXPECT_GT(path.points.size(), 10u);
  ASSERT_EQ(r.path.points.size(), path.points.size());
  for (size_t i = 0; i < path.points.size(); ++i) {
    EXPECT_EQ(r.path.points[i].row, path.points[i].row);
    EXPECT_EQ(r.path.points[i].u, path.points[i].u);
  }
  const auto cmd = pl::pure_pursuit(path, pl::CameraIntrinsics::from_kitti(*lf.kitti_calib), o.pursuit);
  EXPECT_TRUE(cmd.valid);
  EXPECT_EQ(r.command.valid, cmd.valid);
  EXPECT_EQ(r.command.v, cmd.v);
  EXPECT_EQ(r.command.omega, cmd.omega);
  EXPECT_EQ(r.command.target_u, cmd.target_u);
  // Without intrinsics (frame or options) there is a path but no command.
  Frame f = lf.frame();
  f.camera.reset();
  const Result n = pipe.process(f);
  EXPECT_EQ(n.path.points.size(), path.points.size());
  EXPECT_FALSE(n.command.valid);
}

TEST(RobotPipeline, OrfdDepthMatchesDepth3AndReusesAcrossFrameSizes) {
  Pipeline pipe(engine());
  Result r;  // reused across frames of three sizes
  const LoadedFrame a = kitti_scan("000000");   // 1224 x 370
  pipe.process(a.frame(), r);
  EXPECT_EQ(r.camera_size, cv::Size(1224, 370));
  EXPECT_EQ(r.mask.size(), cv::Size(1224, 370));
  EXPECT_EQ(pipe.last_adi().size(), cv::Size(1224, 370));

  const LoadedFrame o = orfd_frame("1623721491895");  // 1280 x 720, depth3
  ASSERT_FALSE(o.lidar);
  ASSERT_TRUE(o.orfd_calib.has_value());
  pipe.process(o.frame(), r);
  EXPECT_EQ(r.geometry, GeometryKind::Depth3);
  EXPECT_EQ(r.camera_size, cv::Size(1280, 720));
  EXPECT_EQ(r.prob.size(), cv::Size(1280, 720));
  EXPECT_EQ(r.heatmap.size(), cv::Size(1280, 720));
  EXPECT_TRUE(pipe.last_adi().empty());
  const pl::PlanarTensor d3 = pl::depth3_to_tensor(pl::read_orfd_dense_depth(kOrfd / "dense_depth" / "1623721491895.png"), {kW, kH});
  EXPECT_EQ(max_abs_diff(pipe.last_input("geo"), d3.data), 0.0);
  EXPECT_EQ(max_abs_diff(pipe.last_input("rgb"), pl::rgb_to_tensor(o.bgr, {kW, kH}).data), 0.0);

  const LoadedFrame b = kitti_scan("000001");   // back to LiDAR, 1242 x 375
  pipe.process(b.frame(), r);
  EXPECT_EQ(r.camera_size, cv::Size(1242, 375));
  EXPECT_TRUE(mats_equal(pipe.last_adi(), pl::compute_adi(b.points, *b.kitti_calib, b.bgr.size())));
}

TEST(RobotPipeline, KittiRoadDepthU16AndEmptyGeometry) {
  Pipeline pipe(engine());
  FrameFiles f;
  f.rgb = kData / "kitti_road" / "testing" / "image_2" / "um_000000.png";
  f.depth = kData / "kitti_road" / "testing" / "depth_u16" / "um_000000.png";
  f.calib = kData / "kitti_road" / "testing" / "calib" / "um_000000.txt";
  const LoadedFrame lf = load_frame(f);
  ASSERT_TRUE(lf.kitti_calib.has_value());
  const Result r = pipe.process(lf.frame());
  EXPECT_EQ(r.geometry, GeometryKind::Depth3);
  const auto d3 = pl::depth3_to_tensor(pl::read_kitti_depth_u16(f.depth), {kW, kH});
  EXPECT_EQ(max_abs_diff(pipe.last_input("geo"), d3.data), 0.0);

  // No geometry at all: refused unless asked for; with empty_geometry the ADI is all zero, so the
  // geo input is (0 - mean) / std per channel.
  Frame none;
  none.bgr = lf.bgr;
  EXPECT_THROW(pipe.process(none), Error);
  none.empty_geometry = true;
  const Result e = pipe.process(none);
  EXPECT_EQ(e.geometry, GeometryKind::Adi);
  const auto geo = pipe.last_input("geo");
  const auto& n = pl::ChannelNormalization::imagenet();
  const size_t plane = size_t(kH) * kW;
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(geo[size_t(c) * plane + 17], (0.f - n.mean[c]) / n.stddev[c]);
}

TEST(RobotPipeline, BadFramesAreClearErrorsAndThePipelineStaysUsable) {
  Pipeline pipe(engine());
  const LoadedFrame lf = kitti_scan("000001");
  Frame f = lf.frame();
  f.bgr = cv::Mat(10, 10, CV_8UC1, cv::Scalar(0));
  try {
    pipe.process(f);
    FAIL() << "grey image accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("8-bit 3-channel"), std::string::npos) << e.what();
  }
  std::vector<pl::LidarPoint> pts(lf.points.begin(), lf.points.end());
  pts[42].y = std::numeric_limits<float>::quiet_NaN();
  Frame g = lf.frame();
  g.points = pts;
  try {
    pipe.process(g);
    FAIL() << "NaN point accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("42"), std::string::npos) << e.what();
  }
  PipelineOptions depth_only;
  depth_only.geometry = GeometryKind::Depth3;
  Pipeline pd(engine(), depth_only);
  EXPECT_THROW(pd.process(lf.frame()), Error);
  // Still works after the failures.
  const Result r = pipe.process(lf.frame());
  EXPECT_EQ(r.mask.size(), cv::Size(1242, 375));
}

TEST(RobotPipeline, PlanWithoutTheInputsIsRefusedListingWhatItHas) {
  PipelineOptions o;
  o.geo_input = "depth";
  try {
    Pipeline p(engine(), o);
    FAIL() << "accepted a missing input";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'depth'"), std::string::npos) << m;
    EXPECT_NE(m.find("rgb 1x3x96x320"), std::string::npos) << m;
  }
}

TEST(RobotEngine, FromFileAndFromMemoryAgree) {
  const fs::path dir = temp_dir("engine_mem");
  const fs::path file = dir / "m.plan";
  plan::save_plan(engine()->plan(), file);
  std::ifstream in(file, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.log_config = false;
  const auto a = load_engine(file, eo);
  const auto b = load_engine(std::span<const uint8_t>(bytes), eo, "embedded");
  EXPECT_EQ(a->plan_hash(), b->plan_hash());
  const LoadedFrame lf = kitti_scan("000000");
  const Result ra = Pipeline(a).process(lf.frame());
  const Result rb = Pipeline(b).process(lf.frame());
  EXPECT_TRUE(mats_equal(ra.prob_input, rb.prob_input));
  // Not profiled: transfers are reported as not measured.
  EXPECT_FALSE(ra.latency.transfers_measured);
  // Corrupt bytes: an error naming the origin.
  std::vector<uint8_t> bad(bytes.begin(), bytes.begin() + 100);
  try {
    load_engine(std::span<const uint8_t>(bad), eo, "embedded");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("embedded"), std::string::npos) << e.what();
  }
}

TEST(RobotLatency, SummaryIsPerFieldMedianMeanMinMax) {
  std::vector<Latency> v(3);
  v[0].model_ms = 3, v[1].model_ms = 1, v[2].model_ms = 8;
  v[0].total_ms = 10, v[1].total_ms = 20, v[2].total_ms = 30;
  for (auto& l : v) l.transfers_measured = true;
  const auto s = summarize(v);
  EXPECT_EQ(s.frames, 3);
  EXPECT_DOUBLE_EQ(s.median.model_ms, 3);
  EXPECT_DOUBLE_EQ(s.mean.model_ms, 4);
  EXPECT_DOUBLE_EQ(s.min.model_ms, 1);
  EXPECT_DOUBLE_EQ(s.max.model_ms, 8);
  EXPECT_DOUBLE_EQ(s.median.total_ms, 20);
  v.pop_back();
  EXPECT_DOUBLE_EQ(summarize(v).median.model_ms, 2);  // even count: mean of the middle two
  EXPECT_NE(format_latency_summary(s).find("model"), std::string::npos);
}

// ---- eval driver on hand-made datasets -----------------------------------------------------------

namespace {

const cv::Vec3b kRoad(255, 0, 255), kNot(0, 0, 255), kDontCare(0, 0, 0);  // BGR: magenta, red, black

void write_kitti_frame(const fs::path& root, const std::string& id, const std::vector<cv::Vec3b>& gt, int w, int h,
                       bool with_gt = true) {
  fs::create_directories(root / "image_2");
  fs::create_directories(root / "gt_image_2");
  cv::imwrite((root / "image_2" / (id + ".png")).string(), cv::Mat(h, w, CV_8UC3, cv::Scalar(40, 80, 120)));
  if (!with_gt) return;
  cv::Mat g(h, w, CV_8UC3);
  for (int i = 0; i < w * h; ++i) g.at<cv::Vec3b>(i / w, i % w) = gt[size_t(i)];
  const size_t u = id.find('_');
  cv::imwrite((root / "gt_image_2" / (id.substr(0, u) + "_road" + id.substr(u) + ".png")).string(), g);
}

cv::Mat prob_map(int w, int h, std::vector<float> v) { return cv::Mat(h, w, CV_32F, v.data()).clone(); }

}  // namespace

TEST(RobotEval, KittiProtocolOnAHandMadeSet) {
  const fs::path root = temp_dir("eval_kitti");
  // Frame A (4 x 2): GT  road road not  not   | p 0.905 0.605 0.405 0.105
  //                      road dc   not  road  |   0.305 0.990 0.705 0.805
  // Frame B:             road road road not   |   0.955 0.205 0.555 0.655
  //                      not  not  not  dc    |   0.055 0.455 0.355 0.500
  write_kitti_frame(root, "um_000000", {kRoad, kRoad, kNot, kNot, kRoad, kDontCare, kNot, kRoad}, 4, 2);
  write_kitti_frame(root, "um_000001", {kRoad, kRoad, kRoad, kNot, kNot, kNot, kNot, kDontCare}, 4, 2);
  write_kitti_frame(root, "um_000002", {}, 4, 2, /*with_gt=*/false);
  ScanOptions so;
  so.allow_missing_geometry = true;
  const DatasetScan scan = scan_dataset(root, Protocol::Kitti, so);
  ASSERT_EQ(scan.samples.size(), 2u);
  bool noted = false;
  for (const auto& n : scan.notes) noted |= n.find("um_000002: left out, no ground truth") != std::string::npos;
  EXPECT_TRUE(noted);
  const std::map<std::string, cv::Mat> probs = {
      {"um_000000", prob_map(4, 2, {0.905f, 0.605f, 0.405f, 0.105f, 0.305f, 0.990f, 0.705f, 0.805f})},
      {"um_000001", prob_map(4, 2, {0.955f, 0.205f, 0.555f, 0.655f, 0.055f, 0.455f, 0.355f, 0.500f})}};
  int calls = 0;
  const EvalReport r = evaluate(scan.samples, Protocol::Kitti, [&](const EvalSample& s, const LoadedFrame& f) {
    ++calls;
    EXPECT_TRUE(f.empty_geometry);
    return probs.at(s.files.id);
  });
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(r.frames, 2);
  // Valid road p: .905 .605 .305 .805 .955 .205 .555 (7); non-road: .405 .105 .705 .655 .055 .455 .355 (7).
  // Road where p >= t. F is largest for t in (0.105, 0.205]: TP 7, FP 5 -> PRE 7/12, REC 1,
  // F 14/19; the first such threshold is 0.11. IoU = 7 / (7 + 5 + 0).
  const auto& k = r.kitti;
  EXPECT_NEAR(k.best_threshold, 0.11, 1e-12);
  EXPECT_EQ(k.tp, 7u);
  EXPECT_EQ(k.fp, 5u);
  EXPECT_EQ(k.fn, 0u);
  EXPECT_EQ(k.tn, 2u);
  EXPECT_EQ(k.positives, 7u);
  EXPECT_EQ(k.negatives, 7u);
  EXPECT_NEAR(k.max_f, 14.0 / 19.0, 1e-9);
  EXPECT_NEAR(k.precision, 7.0 / 12.0, 1e-9);
  EXPECT_NEAR(k.recall, 1.0, 1e-12);
  EXPECT_NEAR(k.iou, 7.0 / 12.0, 1e-12);
  // AP (11 recall levels, max precision at recall >= level): levels 0..0.4 -> 1 (t in (0.705, 0.805]:
  // TP 3, FP 0, REC 3/7); 0.5..0.7 -> 5/7 (t in (0.455, 0.555]: TP 5, FP 2); 0.8..1.0 -> 7/12.
  EXPECT_NEAR(k.average_precision, (5.0 + 3.0 * 5.0 / 7.0 + 3.0 * 7.0 / 12.0) / 11.0, 1e-9);
  EXPECT_NE(format_report(r).find("MaxF 73.68 %"), std::string::npos) << format_report(r);
}

TEST(RobotEval, OrfdProtocolOnAHandMadeSet) {
  const fs::path root = temp_dir("eval_orfd");
  for (const char* d : {"image_data", "gt_image"}) fs::create_directories(root / d);
  auto frame = [&](const std::string& ts, std::vector<uint8_t> gt) {
    cv::imwrite((root / "image_data" / (ts + ".png")).string(), cv::Mat(2, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
    cv::imwrite((root / "gt_image" / (ts + "_fillcolor.png")).string(), cv::Mat(2, 4, CV_8U, gt.data()).clone());
  };
  // Frame 1: GT 255 255 0 0 / 255 0 0 255; prediction at 2 x 1: [0.7 0.3], nearest-resized to 4 x 2
  // -> left 2x2 block road: TP 3, FP 1; right block not: TN 3, FN 1.
  frame("100", {255, 255, 0, 0, 255, 0, 0, 255});
  // Frame 2: GT 255 255 255 0 / 0 255 0 0; p 0.6 0.4 0.51 0.2 / 0.5 0.9 0.1 0.8 (p > 0.5: 0.5 is not
  // road) -> TP 3, FN 1, FP 1, TN 3.
  frame("200", {255, 255, 255, 0, 0, 255, 0, 0});
  ScanOptions so;
  so.allow_missing_geometry = true;
  const DatasetScan scan = scan_dataset(root, Protocol::Orfd, so);
  ASSERT_EQ(scan.samples.size(), 2u);
  const EvalReport r = evaluate(scan.samples, Protocol::Orfd, [&](const EvalSample& s, const LoadedFrame&) {
    return s.files.id == "100" ? prob_map(2, 1, {0.7f, 0.3f})
                               : prob_map(4, 2, {0.6f, 0.4f, 0.51f, 0.2f, 0.5f, 0.9f, 0.1f, 0.8f});
  });
  // Total TP 6, FP 2, FN 2, TN 6 -> PRE 0.75, REC 0.75, F 0.75, IoU 0.6.
  EXPECT_EQ(r.orfd.tp, 6u);
  EXPECT_EQ(r.orfd.fp, 2u);
  EXPECT_EQ(r.orfd.fn, 2u);
  EXPECT_EQ(r.orfd.tn, 6u);
  EXPECT_DOUBLE_EQ(r.orfd.precision, 0.75);
  EXPECT_DOUBLE_EQ(r.orfd.recall, 0.75);
  EXPECT_DOUBLE_EQ(r.orfd.f_score, 0.75);
  EXPECT_DOUBLE_EQ(r.orfd.iou, 0.6);
}

TEST(RobotEval, CompareCountsDisagreements) {
  const fs::path root = temp_dir("eval_cmp");
  fs::create_directories(root / "image_data");
  for (const char* ts : {"1", "2"})
    cv::imwrite((root / "image_data" / (std::string(ts) + ".png")).string(), cv::Mat(2, 4, CV_8UC3, cv::Scalar(9, 9, 9)));
  ScanOptions so;
  so.require_gt = false;
  so.allow_missing_geometry = true;
  const auto scan = scan_dataset(root, Protocol::Orfd, so);
  ASSERT_EQ(scan.samples.size(), 2u);
  auto a = [](const EvalSample&, const LoadedFrame&) { return prob_map(4, 2, {.9f, .9f, .1f, .1f, .6f, .4f, .2f, .8f}); };
  // Frame "1": one decision flips (0.6 -> 0.45) and one value moves within its side (0.9 -> 0.7);
  // frame "2": identical. 16 pixels, 1 disagreement, max |diff| 0.2, mean (0.15 + 0.2) / 16.
  auto b = [](const EvalSample& s, const LoadedFrame&) {
    return s.files.id == "1" ? prob_map(4, 2, {.7f, .9f, .1f, .1f, .45f, .4f, .2f, .8f})
                             : prob_map(4, 2, {.9f, .9f, .1f, .1f, .6f, .4f, .2f, .8f});
  };
  const CompareReport r = compare(scan.samples, a, b);
  EXPECT_EQ(r.frames, 2);
  EXPECT_EQ(r.pixels, 16u);
  EXPECT_EQ(r.disagreements, 1u);
  EXPECT_DOUBLE_EQ(r.decision_agreement, 15.0 / 16.0);
  EXPECT_NEAR(r.max_abs_diff, 0.2, 1e-6);
  EXPECT_NEAR(r.mean_abs_diff, 0.35 / 16.0, 1e-6);
  EXPECT_EQ(r.worst_frame, "1");
}

TEST(RobotEval, ScansTheRealFolders) {
  // KITTI road training: both frames have ground truth, neither LiDAR nor depth.
  ScanOptions so;
  EXPECT_THROW(scan_dataset(kData / "kitti_road", Protocol::Kitti, so), Error);
  so.allow_missing_geometry = true;
  const auto road = scan_dataset(kData / "kitti_road", Protocol::Kitti, so);
  ASSERT_EQ(road.samples.size(), 2u);
  EXPECT_EQ(road.samples[0].gt.filename(), "um_road_000000.png");
  EXPECT_EQ(road.samples[0].files.calib.filename(), "um_000000.txt");
  EXPECT_TRUE(road.samples[1].files.calib.empty());  // um_000001 has no calib
  // KITTI object (the LiDAR stand-in): no road ground truth; as a sequence, LiDAR + calib.
  ScanOptions seq;
  seq.require_gt = false;
  const auto obj = scan_dataset(kObj, Protocol::Kitti, seq);
  ASSERT_EQ(obj.samples.size(), 2u);
  EXPECT_EQ(obj.samples[1].files.lidar.filename(), "000001.bin");
  // ORFD: six depth frames, no ground truth in this copy -> nothing to evaluate, and it says why.
  try {
    scan_dataset(kOrfd, Protocol::Orfd, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no ground truth"), std::string::npos) << e.what();
  }
  const auto orfd = scan_dataset(kOrfd, Protocol::Orfd, seq);
  ASSERT_EQ(orfd.samples.size(), 6u);
  EXPECT_EQ(orfd.samples[0].files.depth_format, DepthFormat::OrfdDense);
  EXPECT_THROW(scan_dataset(kData / "missing", Protocol::Kitti, so), Error);
}
