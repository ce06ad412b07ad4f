// vilrt/pipeline/metrics.h — KITTI road (devkit) and ORFD (OFF-Net evaluator) metrics.
//
// KITTI: pixel counts accumulated over the whole set; thresholds t_k = k/(n-1), k = 0..n-1
// (n = 101); road where p >= t. As the devkit's pxEval_maximizeFMeasure: thresholds without a
// true positive are dropped, PRE = TP/(TP+FP+1e-10), REC = TP/P, F = 2 PRE REC/(PRE+REC+1e-10),
// MaxF = max F (first maximum), PRE/REC/IoU (TP/(TP+FP+FN)) at that threshold, AP = 11-point
// interpolated precision at recall levels r = 0, 0.1, ..., 1.0.
// ORFD: road where p > 0.5 at the prediction's resolution, nearest-neighbour resized to the GT,
// one confusion matrix over the set -> F, PRE, REC, IoU.
// Ownership: evaluators own their counters. Thread-safety: an evaluator must not be used from
// several threads at once; distinct evaluators are independent.
// Failure modes: vilrt::Error (InvalidArgument) for size/type mismatches, NaN probabilities, or
// asking for KITTI scores when the ground truth had no road pixel.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "vilrt/pipeline/ground_truth.h"

namespace vilrt::pipeline {

struct KittiRoadScores {
  double max_f = 0, precision = 0, recall = 0, average_precision = 0, iou = 0;
  double best_threshold = 0;
  std::uint64_t tp = 0, fp = 0, fn = 0, tn = 0;  // at best_threshold
  std::uint64_t positives = 0, negatives = 0;     // valid road / valid non-road pixels
  std::vector<double> thresholds, precision_curve, recall_curve, f_curve;  // kept thresholds only
};

class KittiRoadEvaluator {
 public:
  explicit KittiRoadEvaluator(int num_thresholds = 101);
  // prob: CV_32F at the GT resolution (use resize_probability first).
  void add(const cv::Mat& prob, const RoadGroundTruth& gt);
  KittiRoadScores scores() const;
  int images() const { return images_; }
  // Per threshold k: false negatives (road with p < t_k) and false positives (non-road, p >= t_k).
  const std::vector<std::uint64_t>& false_negatives() const { return fn_; }
  const std::vector<std::uint64_t>& false_positives() const { return fp_; }
  const std::vector<double>& thresholds() const { return thresholds_; }

 private:
  std::vector<double> thresholds_;
  std::vector<std::uint64_t> fn_, fp_;
  std::uint64_t pos_ = 0, neg_ = 0;
  int images_ = 0;
};

struct ConfusionScores {
  double f_score = 0, precision = 0, recall = 0, iou = 0, accuracy = 0;  // NaN where 0/0
  std::uint64_t tp = 0, fp = 0, fn = 0, tn = 0;
};
ConfusionScores scores_from_confusion(std::uint64_t tp, std::uint64_t fp, std::uint64_t fn, std::uint64_t tn);

class OrfdEvaluator {
 public:
  explicit OrfdEvaluator(float threshold = 0.5f) : threshold_(threshold) {}
  // prob: CV_32F at any resolution; gt at the original (1280x720) resolution.
  void add(const cv::Mat& prob, const RoadGroundTruth& gt);
  ConfusionScores scores() const { return scores_from_confusion(tp_, fp_, fn_, tn_); }
  int images() const { return images_; }

 private:
  float threshold_;
  std::uint64_t tp_ = 0, fp_ = 0, fn_ = 0, tn_ = 0;
  int images_ = 0;
};

// Two probability maps of one size (e.g. two backends): decisions p > threshold compared.
struct ProbabilityComparison {
  std::uint64_t pixels = 0, disagreements = 0;
  double decision_agreement = 1.0;  // 1 - disagreements / pixels
  double max_abs_diff = 0, mean_abs_diff = 0;
};
ProbabilityComparison compare_probabilities(const cv::Mat& a, const cv::Mat& b, float threshold = 0.5f);

}  // namespace vilrt::pipeline
