#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/ground_truth.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/path.h"
#include "vilrt/pipeline/postprocess.h"

using namespace vilrt::pipeline;
using vilrt::pipeline::test::data;

TEST(PipelinePostprocess, SigmoidIsStableAndExact) {
  std::vector<float> logits;
  for (int i = -400; i <= 400; ++i) logits.push_back(i * 0.25f);  // -100 .. 100
  cv::Mat p = sigmoid_probabilities(logits, 1, static_cast<int>(logits.size()));
  for (std::size_t i = 0; i < logits.size(); ++i) {
    const double ref = 1.0 / (1.0 + std::exp(-static_cast<double>(logits[i])));
    ASSERT_TRUE(std::isfinite(p.at<float>(0, static_cast<int>(i))));
    ASSERT_NEAR(p.at<float>(0, static_cast<int>(i)), ref, 1e-7 + 1e-6 * ref);
  }
  EXPECT_EQ(p.at<float>(0, 400), 0.5f);
  cv::Mat m = (cv::Mat_<float>(1, 2) << 0, 2);
  cv::Mat q = sigmoid_probabilities(m);
  EXPECT_NEAR(q.at<float>(0, 1), 1 / (1 + std::exp(-2.0)), 1e-7);
}

TEST(PipelinePostprocess, MaskIsDecidedThenNearestResized) {
  cv::Mat p = (cv::Mat_<float>(2, 2) << 0.2f, 0.6f, 0.5f, 0.9f);
  cv::Mat m = road_mask(p, {4, 4});
  const int expect[2][2] = {{0, 255}, {0, 255}};  // 0.5 is not > 0.5
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(m.at<std::uint8_t>(y, x), expect[y / 2][x / 2]) << x << "," << y;
}

TEST(PipelinePostprocess, HeatmapAndOverlay) {
  cv::Mat p = (cv::Mat_<float>(1, 2) << 0.f, 1.f);
  cv::Mat h = confidence_heatmap(p, {4, 2});
  ASSERT_EQ(h.type(), CV_8UC3);
  ASSERT_EQ(h.size(), cv::Size(4, 2));
  const cv::Vec3b lo = h.at<cv::Vec3b>(0, 0), hi = h.at<cv::Vec3b>(0, 3);
  EXPECT_GT(lo[0], lo[2]);  // low confidence: blue
  EXPECT_GT(hi[2], hi[0]);  // high confidence: red

  cv::Mat img(2, 2, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat mask = (cv::Mat_<std::uint8_t>(2, 2) << 255, 0, 0, 1);
  OverlayOptions o;
  o.alpha = 0.5;
  o.tint_bgr = cv::Scalar(0, 255, 0);
  cv::Mat ov = overlay_mask(img, mask, o);
  EXPECT_EQ(ov.at<cv::Vec3b>(0, 0), cv::Vec3b(50, 178, 50));  // 0.5*100 + 0.5*255 = 177.5 -> 178
  EXPECT_EQ(ov.at<cv::Vec3b>(1, 1), cv::Vec3b(50, 178, 50));
  EXPECT_EQ(ov.at<cv::Vec3b>(0, 1), cv::Vec3b(100, 100, 100));
}

namespace {
cv::Mat blank(int w, int h) { return cv::Mat::zeros(h, w, CV_8U); }
void fill_run(cv::Mat& m, int y, int l, int r) { m.row(y).colRange(l, r + 1).setTo(255); }
}  // namespace

TEST(PipelinePath, TrapezoidCentres) {
  cv::Mat m = blank(100, 60);
  for (int y = 20; y < 60; ++y) fill_run(m, y, 40 - (y - 20) / 2, 60 + (y - 20) / 4);
  PathOptions o;
  o.smooth_window = 1;
  CenterPath p = extract_center_path(m, o);
  ASSERT_EQ(p.points.size(), 40u);
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const int y = 59 - static_cast<int>(i);
    EXPECT_EQ(p.points[i].row, y);
    EXPECT_EQ(p.points[i].left, 40 - (y - 20) / 2);
    EXPECT_EQ(p.points[i].right, 60 + (y - 20) / 4);
    EXPECT_DOUBLE_EQ(p.points[i].u, (40 - (y - 20) / 2 + 60 + (y - 20) / 4) / 2.0);
  }
}

TEST(PipelinePath, MedianThenMeanSmoother) {
  cv::Mat m = blank(40, 6);
  for (int y = 0; y < 6; ++y) fill_run(m, y, y % 2 ? 12 : 10, y % 2 ? 22 : 20);  // centres 15 / 17
  PathOptions o;
  o.smooth_window = 3;
  CenterPath p = extract_center_path(m, o);
  ASSERT_EQ(p.points.size(), 6u);
  // bottom-up rows 5..0 -> raw 17, 15, 17, 15, 17, 15
  // running median (window 3, cut at the ends): 16, 17, 15, 17, 15, 16
  // running mean of that:                       16.5, 16, 49/3, 47/3, 16, 15.5
  const double expect[6] = {16.5, 16, 49.0 / 3, 47.0 / 3, 16, 15.5};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(p.points[i].u, expect[i], 1e-12) << i;

  // A single-row glitch (half-labelled row) is rejected by the median.
  cv::Mat g = blank(200, 30);
  for (int y = 0; y < 30; ++y) fill_run(g, y, 50, 150);  // centre 100
  g.row(29).setTo(0);
  fill_run(g, 29, 50, 90);  // bottom row centre 70
  o.smooth_window = 5;
  p = extract_center_path(g, o);
  ASSERT_EQ(p.points.size(), 30u);
  EXPECT_DOUBLE_EQ(p.points[0].raw_u, 70);
  for (const auto& pt : p.points) EXPECT_DOUBLE_EQ(pt.u, 100) << pt.row;
}

TEST(PipelinePath, ForkGapStartAndNoise) {
  cv::Mat m = blank(100, 60);
  for (int y = 40; y < 55; ++y) fill_run(m, y, 40, 60);
  fill_run(m, 57, 0, 10);               // a run far from the start column, with rows 55..59 otherwise empty
  for (int y = 25; y < 40; ++y) {
    fill_run(m, y, 20, 45);             // overlaps [40, 60] by 6
    fill_run(m, y, 50, 80);             // overlaps by 11: followed
    fill_run(m, y, 47, 48);             // narrower than min_run_px: ignored
  }
  // row 24 empty: gap; rows above are not reached
  for (int y = 0; y < 24; ++y) fill_run(m, y, 0, 99);
  PathOptions o;
  o.smooth_window = 1;
  CenterPath p = extract_center_path(m, o);
  ASSERT_FALSE(p.empty());
  // Row 57 has only [0, 10]; it is the nearest run to column 49.5, so the path starts there, but
  // row 56 has nothing overlapping it -> that path is one point long.
  ASSERT_EQ(p.points.size(), 1u);
  EXPECT_EQ(p.points[0].row, 57);

  m.row(57).setTo(0);
  p = extract_center_path(m, o);
  ASSERT_EQ(p.points.size(), 30u);  // rows 54 .. 25
  EXPECT_EQ(p.points.front().row, 54);
  EXPECT_EQ(p.points[14].left, 40);
  EXPECT_EQ(p.points[15].row, 39);
  EXPECT_EQ(p.points[15].left, 50);
  EXPECT_EQ(p.points[15].right, 80);
  EXPECT_EQ(p.points.back().row, 25);

  EXPECT_TRUE(extract_center_path(blank(30, 20)).empty());
}

TEST(PipelinePath, GroundProjectionAndPurePursuitHandCase) {
  CameraIntrinsics k{100, 100, 50, 50};
  PurePursuitOptions o;
  o.camera_height_m = 1.5;
  o.lookahead_m = 5.0;
  o.speed_mps = 1.0;
  auto g = pixel_to_ground(60, 75, k, o);  // forward = 1.5 * 100 / 25 = 6, left = -(10/100) * 6
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->forward_m, 6.0, 1e-12);
  EXPECT_NEAR(g->left_m, -0.6, 1e-12);
  EXPECT_FALSE(pixel_to_ground(60, 50, k, o));  // horizon
  EXPECT_FALSE(pixel_to_ground(60, 20, k, o));  // sky

  CenterPath path;
  for (int row : {99, 75, 60}) {
    PathPoint p;
    p.row = row;
    p.u = p.raw_u = 60;
    path.points.push_back(p);
  }
  DriveCommand c = pure_pursuit(path, k, o);
  ASSERT_TRUE(c.valid);
  EXPECT_TRUE(c.reached_lookahead);
  EXPECT_EQ(c.target_v, 75);  // row 99 is 3.06 m away, row 75 is 6.03 m >= 5 m
  const double kappa = 2 * -0.6 / (36 + 0.36);
  EXPECT_NEAR(c.curvature, kappa, 1e-12);
  EXPECT_NEAR(c.omega, kappa, 1e-12);  // v = 1
  EXPECT_NEAR(c.v, 1.0, 1e-12);

  o.speed_mps = 10;
  o.max_omega_rad_s = 0.2;
  c = pure_pursuit(path, k, o);
  EXPECT_NEAR(c.omega, -0.2, 1e-12);
  EXPECT_NEAR(c.v, 0.2 / std::fabs(kappa), 1e-9);

  o.lookahead_m = 100;  // farther than any point: farthest projectable one is used
  c = pure_pursuit(path, k, o);
  EXPECT_TRUE(c.valid);
  EXPECT_FALSE(c.reached_lookahead);
  EXPECT_EQ(c.target_v, 60);

  EXPECT_FALSE(pure_pursuit(CenterPath{}, k, o).valid);
}

TEST(PipelinePath, PitchedCamera) {
  CameraIntrinsics k{100, 100, 50, 50};
  PurePursuitOptions o;
  o.camera_height_m = 1.5;
  o.camera_pitch_rad = 0.1;  // optical axis hits the ground at h / tan(pitch)
  auto g = pixel_to_ground(50, 50, k, o);
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->forward_m, 1.5 / std::tan(0.1), 1e-9);
  EXPECT_NEAR(g->left_m, 0.0, 1e-12);
}

TEST(PipelinePath, RealKittiGroundTruthAsPrediction) {
  // The road ground truth of um_000000 used as a perfect mask: the path must stay on the road and
  // the pure-pursuit target must lie on the path, at least lookahead_m ahead.
  RoadGroundTruth gt = read_kitti_road_gt(data("kitti_road/gt_image_2/um_road_000000.png"));
  cv::Mat mask = gt.road * 255;
  CenterPath p = extract_center_path(mask);
  KittiCalib calib = read_kitti_calib(data("kitti_road/calib/um_000000.txt"));
  PurePursuitOptions o;
  DriveCommand c = pure_pursuit(p, CameraIntrinsics::from_kitti(calib), o);
  auto dir = vilrt::pipeline::test::scratch("path");
  cv::Mat rgb = read_image_bgr(data("kitti_road/image_2/um_000000.png"));
  write_png(dir / "overlay.png", draw_path(overlay_mask(rgb, mask), p, c));
  write_path_json(dir / "path.json", p, c);
  ASSERT_GT(p.points.size(), 50u);
  EXPECT_GE(p.points.front().row, mask.rows - 10);
  const std::size_t half = PathOptions{}.smooth_window / 2;
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    ASSERT_GT(mask.at<std::uint8_t>(pt.row, static_cast<int>(std::lround(pt.raw_u))), 0);
    // Inside the path the smoothed centre stays in its row's run; within half a window of the
    // ends (row 370 of this GT is half labelled, the road tip jumps) it may be a few px off.
    const bool end = i < half || i + half >= p.points.size();
    const double slack = end ? 10.0 : 0.0;
    ASSERT_GE(pt.u, pt.left - slack) << i;
    ASSERT_LE(pt.u, pt.right + slack) << i;
  }
  ASSERT_TRUE(c.valid);
  EXPECT_TRUE(c.reached_lookahead);
  EXPECT_GE(std::hypot(c.target.forward_m, c.target.left_m), o.lookahead_m);
  EXPECT_LT(std::fabs(c.omega), o.max_omega_rad_s + 1e-12);

  std::ifstream in(dir / "path.json");
  nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["points"].size(), p.points.size());
  EXPECT_EQ(j["command"]["valid"].get<bool>(), true);
  EXPECT_DOUBLE_EQ(j["command"]["omega_rad_s"].get<double>(), c.omega);
  EXPECT_DOUBLE_EQ(j["pursuit_options"]["lookahead_m"].get<double>(), o.lookahead_m);
  EXPECT_EQ(j["points"][0]["row"].get<int>(), p.points[0].row);
}
