#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "vilrt/pipeline/ground_truth.h"
#include "vilrt/pipeline/metrics.h"

using namespace vilrt::pipeline;
using vilrt::pipeline::test::data;

namespace {
RoadGroundTruth make_gt(std::initializer_list<int> road, std::initializer_list<int> valid) {
  RoadGroundTruth g;
  g.road = cv::Mat(1, static_cast<int>(road.size()), CV_8U);
  g.valid = cv::Mat(1, static_cast<int>(valid.size()), CV_8U);
  int i = 0;
  for (int v : road) g.road.at<std::uint8_t>(0, i++) = static_cast<std::uint8_t>(v);
  i = 0;
  for (int v : valid) g.valid.at<std::uint8_t>(0, i++) = static_cast<std::uint8_t>(v);
  return g;
}
cv::Mat row(std::initializer_list<float> v) {
  cv::Mat m(1, static_cast<int>(v.size()), CV_32F);
  int i = 0;
  for (float f : v) m.at<float>(0, i++) = f;
  return m;
}
}  // namespace

// Road pixels p = 0.875, 0.75, 0.3125; non-road p = 0.625, 0.125; a don't-care pixel (p = 0.9,
// not road) is excluded. Split over two images to exercise accumulation. By hand:
//   k <= 12 (t <= .125):  TP 3 FP 2 -> PRE .6,  REC 1,   F .75
//   k 13..31:             TP 3 FP 1 -> PRE .75, REC 1,   F 6/7   <- MaxF, first at k = 13
//   k 32..62:             TP 2 FP 1 -> PRE 2/3, REC 2/3, F 2/3
//   k 63..75:             TP 2 FP 0 -> PRE 1,   REC 2/3, F .8
//   k 76..87:             TP 1 FP 0 -> PRE 1,   REC 1/3, F .5
//   k >= 88:              TP 0 -> dropped
// AP (11-point): recall >= 0, .1, .2, .3 -> max PRE 1; .4, .5, .6 -> 1; .7 .. 1.0 -> .75
//   -> (7 * 1 + 4 * .75) / 11 = 10/11. IoU at k = 13: 3 / (3 + 1 + 0) = .75.
TEST(PipelineMetrics, KittiHandComputed) {
  KittiRoadEvaluator ev;
  ev.add(row({0.875f, 0.625f, 0.9f}), make_gt({1, 0, 0}, {1, 1, 0}));
  ev.add(row({0.75f, 0.3125f, 0.125f}), make_gt({1, 1, 0}, {1, 1, 1}));
  KittiRoadScores s = ev.scores();
  EXPECT_EQ(s.positives, 3u);
  EXPECT_EQ(s.negatives, 2u);
  EXPECT_NEAR(s.max_f, 6.0 / 7.0, 1e-9);
  EXPECT_NEAR(s.precision, 0.75, 1e-9);
  EXPECT_NEAR(s.recall, 1.0, 1e-12);
  EXPECT_NEAR(s.best_threshold, 0.13, 1e-12);
  EXPECT_NEAR(s.average_precision, 10.0 / 11.0, 1e-9);
  EXPECT_NEAR(s.iou, 0.75, 1e-12);
  EXPECT_EQ(s.tp, 3u);
  EXPECT_EQ(s.fp, 1u);
  EXPECT_EQ(s.fn, 0u);
  EXPECT_EQ(s.tn, 1u);
  EXPECT_EQ(s.thresholds.size(), 88u);  // k = 0..87 kept
  EXPECT_EQ(ev.false_positives()[12], 2u);
  EXPECT_EQ(ev.false_positives()[13], 1u);
  EXPECT_EQ(ev.false_negatives()[31], 0u);
  EXPECT_EQ(ev.false_negatives()[32], 1u);
}

TEST(PipelineMetrics, KittiCountsMatchDirectCounting) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.05f, 1.05f);
  std::bernoulli_distribution b(0.4), v(0.9);
  KittiRoadEvaluator ev;
  std::vector<std::uint64_t> fn(101, 0), fp(101, 0);
  for (int img = 0; img < 3; ++img) {
    cv::Mat p(17, 23, CV_32F);
    RoadGroundTruth g{cv::Mat(17, 23, CV_8U), cv::Mat(17, 23, CV_8U)};
    for (int i = 0; i < 17 * 23; ++i) {
      // include values exactly on thresholds
      p.ptr<float>()[i] = (i % 7 == 0) ? static_cast<float>((i % 101) / 100.0) : u(rng);
      g.road.ptr<std::uint8_t>()[i] = b(rng);
      g.valid.ptr<std::uint8_t>()[i] = v(rng);
    }
    ev.add(p, g);
    for (int k = 0; k <= 100; ++k) {
      const double t = k / 100.0;
      for (int i = 0; i < 17 * 23; ++i) {
        if (!g.valid.ptr<std::uint8_t>()[i]) continue;
        const bool pred = static_cast<double>(p.ptr<float>()[i]) >= t;
        if (g.road.ptr<std::uint8_t>()[i] && !pred) ++fn[k];
        if (!g.road.ptr<std::uint8_t>()[i] && pred) ++fp[k];
      }
    }
  }
  for (int k = 0; k <= 100; ++k) {
    EXPECT_EQ(ev.false_negatives()[k], fn[k]) << k;
    EXPECT_EQ(ev.false_positives()[k], fp[k]) << k;
  }
}

TEST(PipelineMetrics, KittiNeedsRoadPixels) {
  KittiRoadEvaluator ev;
  ev.add(row({0.5f}), make_gt({0}, {1}));
  vilrt::pipeline::test::expect_error([&] { ev.scores(); }, vilrt::ErrorCategory::InvalidArgument, {"no valid road"});
  vilrt::pipeline::test::expect_error([&] { ev.add(row({0.5f, 0.1f}), make_gt({0}, {1})); },
                                      vilrt::ErrorCategory::InvalidArgument, {"does not match"});
}

TEST(PipelineMetrics, OrfdHandComputed) {
  // 2x2 prediction, nearest-resized to a 4x4 GT: each decision covers a 2x2 block.
  //   prob: [.9 .2; .5 .7] -> decisions [1 0; 0 1] (0.5 is not > 0.5)
  cv::Mat p = (cv::Mat_<float>(2, 2) << 0.9f, 0.2f, 0.5f, 0.7f);
  RoadGroundTruth g{cv::Mat::zeros(4, 4, CV_8U), cv::Mat::ones(4, 4, CV_8U)};
  g.road(cv::Rect(0, 0, 4, 2)).setTo(1);  // top half road
  // top-left block: 4 TP; top-right: 4 FN; bottom-left: 4 TN; bottom-right: 4 FP
  OrfdEvaluator ev;
  ev.add(p, g);
  ev.add(p, g);  // one confusion matrix over the set
  ConfusionScores s = ev.scores();
  EXPECT_EQ(s.tp, 8u);
  EXPECT_EQ(s.fn, 8u);
  EXPECT_EQ(s.tn, 8u);
  EXPECT_EQ(s.fp, 8u);
  EXPECT_DOUBLE_EQ(s.precision, 0.5);
  EXPECT_DOUBLE_EQ(s.recall, 0.5);
  EXPECT_DOUBLE_EQ(s.f_score, 0.5);
  EXPECT_DOUBLE_EQ(s.iou, 8.0 / 24.0);
  EXPECT_DOUBLE_EQ(s.accuracy, 0.5);

  ConfusionScores t = scores_from_confusion(90, 10, 30, 870);
  EXPECT_DOUBLE_EQ(t.precision, 0.9);
  EXPECT_DOUBLE_EQ(t.recall, 0.75);
  EXPECT_NEAR(t.f_score, 2 * 0.9 * 0.75 / 1.65, 1e-12);
  EXPECT_DOUBLE_EQ(t.iou, 90.0 / 130.0);
  EXPECT_TRUE(std::isnan(scores_from_confusion(0, 0, 0, 5).precision));
}

TEST(PipelineMetrics, CompareProbabilities) {
  cv::Mat a = (cv::Mat_<float>(1, 4) << 0.1f, 0.6f, 0.49f, 0.9f);
  cv::Mat b = (cv::Mat_<float>(1, 4) << 0.1f, 0.4f, 0.51f, 0.8f);
  ProbabilityComparison c = compare_probabilities(a, b);
  EXPECT_EQ(c.pixels, 4u);
  EXPECT_EQ(c.disagreements, 2u);
  EXPECT_DOUBLE_EQ(c.decision_agreement, 0.5);
  EXPECT_NEAR(c.max_abs_diff, 0.2, 1e-6);
  EXPECT_NEAR(c.mean_abs_diff, (0 + 0.2 + 0.02 + 0.1) / 4, 1e-6);
}

TEST(PipelineGroundTruth, KittiRoadCounts) {
  // Counts given in the data README for um_road_000000: 61,316 road, 398,964 not road, 5,470 black.
  RoadGroundTruth g = read_kitti_road_gt(data("kitti_road/gt_image_2/um_road_000000.png"));
  ASSERT_EQ(g.road.size(), cv::Size(1242, 375));
  int road = 0, notroad = 0, dontcare = 0;
  for (int y = 0; y < g.road.rows; ++y)
    for (int x = 0; x < g.road.cols; ++x) {
      const bool v = g.valid.at<std::uint8_t>(y, x), r = g.road.at<std::uint8_t>(y, x);
      if (!v) ++dontcare;
      else if (r) ++road;
      else ++notroad;
    }
  EXPECT_EQ(road, 61316);
  EXPECT_EQ(notroad, 398964);
  EXPECT_EQ(dontcare, 5470);

  // Evaluating the GT against itself (as probabilities 0/1) gives MaxF = PRE = REC = IoU = AP = 1.
  cv::Mat p;
  g.road.convertTo(p, CV_32F);
  KittiRoadEvaluator ev;
  ev.add(p, g);
  KittiRoadScores s = ev.scores();
  EXPECT_NEAR(s.max_f, 1.0, 1e-9);
  EXPECT_NEAR(s.iou, 1.0, 1e-12);
  EXPECT_NEAR(s.average_precision, 1.0, 1e-9);
  EXPECT_EQ(s.positives, 61316u);
}

TEST(PipelineGroundTruth, KittiColourCoding) {
  cv::Mat bgr(1, 3, CV_8UC3);
  bgr.at<cv::Vec3b>(0, 0) = {255, 0, 255};  // magenta: road
  bgr.at<cv::Vec3b>(0, 1) = {0, 0, 255};    // red: not road
  bgr.at<cv::Vec3b>(0, 2) = {0, 0, 0};      // black: don't care
  RoadGroundTruth g = decode_kitti_road_gt(bgr, "mem");
  EXPECT_EQ(g.road.at<std::uint8_t>(0, 0), 1);
  EXPECT_EQ(g.valid.at<std::uint8_t>(0, 0), 1);
  EXPECT_EQ(g.road.at<std::uint8_t>(0, 1), 0);
  EXPECT_EQ(g.valid.at<std::uint8_t>(0, 1), 1);
  EXPECT_EQ(g.valid.at<std::uint8_t>(0, 2), 0);
}

TEST(PipelineGroundTruth, OrfdMask) {
  auto dir = vilrt::pipeline::test::scratch("orfd_gt");
  cv::Mat m = (cv::Mat_<std::uint8_t>(2, 2) << 255, 0, 0, 255);
  cv::imwrite((dir / "g.png").string(), m);
  RoadGroundTruth g = read_orfd_gt(dir / "g.png");
  EXPECT_EQ(g.road.at<std::uint8_t>(0, 0), 1);
  EXPECT_EQ(g.road.at<std::uint8_t>(0, 1), 0);
  EXPECT_EQ(g.road.at<std::uint8_t>(1, 1), 1);
  EXPECT_EQ(cv::countNonZero(g.valid), 4);
}
