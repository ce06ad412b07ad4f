#include "vilrt/pipeline/metrics.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

void check_pair(const cv::Mat& prob, const RoadGroundTruth& gt, const char* what) {
  if (prob.empty() || prob.type() != CV_32F) fail(ErrorCategory::InvalidArgument, "{}: expected a CV_32F probability map", what);
  if (gt.road.type() != CV_8U || gt.valid.type() != CV_8U || gt.road.size() != gt.valid.size() || gt.road.empty())
    fail(ErrorCategory::InvalidArgument, "{}: ground truth road/valid must be CV_8U of one size", what);
}

}  // namespace

KittiRoadEvaluator::KittiRoadEvaluator(int num_thresholds) {
  if (num_thresholds < 2) fail(ErrorCategory::InvalidArgument, "KITTI evaluator: need at least 2 thresholds");
  for (int k = 0; k < num_thresholds; ++k) thresholds_.push_back(static_cast<double>(k) / (num_thresholds - 1));
  fn_.assign(num_thresholds, 0);
  fp_.assign(num_thresholds, 0);
}

void KittiRoadEvaluator::add(const cv::Mat& prob, const RoadGroundTruth& gt) {
  check_pair(prob, gt, "KITTI evaluator");
  if (prob.size() != gt.road.size())
    fail(ErrorCategory::InvalidArgument, "KITTI evaluator: probability {}x{} does not match ground truth {}x{}", prob.cols,
         prob.rows, gt.road.cols, gt.road.rows);
  const int n = static_cast<int>(thresholds_.size());
  const double scale = n - 1;
  // bin(p) = #{k : t_k <= p} in [0, n]; a road pixel is a false negative at every k >= bin(p),
  // a non-road pixel a false positive at every k < bin(p).
  std::vector<std::uint64_t> pos_hist(n + 1, 0), neg_hist(n + 1, 0);
  for (int y = 0; y < prob.rows; ++y) {
    const float* p = prob.ptr<float>(y);
    const std::uint8_t* r = gt.road.ptr<std::uint8_t>(y);
    const std::uint8_t* v = gt.valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < prob.cols; ++x) {
      if (!v[x]) continue;
      const double pv = p[x];
      if (std::isnan(pv)) fail(ErrorCategory::InvalidArgument, "KITTI evaluator: NaN probability at ({}, {})", x, y);
      int b;
      if (pv < 0)
        b = 0;
      else if (pv >= 1)
        b = n;
      else {
        int k = static_cast<int>(std::floor(pv * scale));  // candidate last threshold <= p
        while (k + 1 < n && thresholds_[k + 1] <= pv) ++k;
        while (k >= 0 && thresholds_[k] > pv) --k;
        b = k + 1;
      }
      (r[x] ? pos_hist : neg_hist)[b]++;
    }
  }
  std::uint64_t cum = 0;
  for (int k = 0; k < n; ++k) {
    cum += pos_hist[k];  // road pixels with bin <= k, i.e. p < t_k
    fn_[k] += cum;
  }
  cum = 0;
  for (int k = n - 1; k >= 0; --k) {
    cum += neg_hist[k + 1];  // non-road pixels with bin >= k+1, i.e. p >= t_k
    fp_[k] += cum;
  }
  for (int b = 0; b <= n; ++b) {
    pos_ += pos_hist[b];
    neg_ += neg_hist[b];
  }
  ++images_;
}

KittiRoadScores KittiRoadEvaluator::scores() const {
  if (pos_ == 0)
    fail(ErrorCategory::InvalidArgument, "KITTI evaluator: the ground truth of the {} image(s) has no valid road pixel",
         images_);
  KittiRoadScores s;
  s.positives = pos_;
  s.negatives = neg_;
  std::vector<std::uint64_t> tp, fp, fn;
  for (std::size_t k = 0; k < thresholds_.size(); ++k) {
    const std::uint64_t t = pos_ - fn_[k];
    if (t == 0) continue;  // recall == 0 and precision == 0: dropped as in the devkit
    const double rec = static_cast<double>(t) / static_cast<double>(pos_);
    const double pre = static_cast<double>(t) / (static_cast<double>(t) + static_cast<double>(fp_[k]) + 1e-10);
    s.thresholds.push_back(thresholds_[k]);
    s.recall_curve.push_back(rec);
    s.precision_curve.push_back(pre);
    s.f_curve.push_back(2.0 * pre * rec / (pre + rec + 1e-10));
    tp.push_back(t);
    fp.push_back(fp_[k]);
    fn.push_back(fn_[k]);
  }
  // 11-point interpolated AP; recall levels i * 0.1 as numpy's arange(0, 1.1, 0.1) produces them.
  double ap = 0;
  for (int i = 0; i <= 10; ++i) {
    const double level = i * 0.1;
    double pmax = 0;
    for (std::size_t j = 0; j < s.recall_curve.size(); ++j)
      if (s.recall_curve[j] >= level) pmax = std::max(pmax, s.precision_curve[j]);
    ap += pmax;
  }
  s.average_precision = ap / 11.0;
  std::size_t best = 0;
  for (std::size_t j = 1; j < s.f_curve.size(); ++j)
    if (s.f_curve[j] > s.f_curve[best]) best = j;  // first maximum, as numpy argmax
  s.max_f = s.f_curve[best];
  s.precision = s.precision_curve[best];
  s.recall = s.recall_curve[best];
  s.best_threshold = s.thresholds[best];
  s.tp = tp[best];
  s.fp = fp[best];
  s.fn = fn[best];
  s.tn = neg_ - fp[best];
  s.iou = static_cast<double>(s.tp) / static_cast<double>(s.tp + s.fp + s.fn);
  return s;
}

ConfusionScores scores_from_confusion(std::uint64_t tp, std::uint64_t fp, std::uint64_t fn, std::uint64_t tn) {
  auto div = [](double a, double b) { return b == 0 ? std::numeric_limits<double>::quiet_NaN() : a / b; };
  ConfusionScores s;
  s.tp = tp;
  s.fp = fp;
  s.fn = fn;
  s.tn = tn;
  s.precision = div(tp, double(tp) + fp);
  s.recall = div(tp, double(tp) + fn);
  s.f_score = div(2.0 * s.precision * s.recall, s.precision + s.recall);
  s.iou = div(tp, double(tp) + fp + fn);
  s.accuracy = div(double(tp) + tn, double(tp) + fp + fn + tn);
  return s;
}

void OrfdEvaluator::add(const cv::Mat& prob, const RoadGroundTruth& gt) {
  check_pair(prob, gt, "ORFD evaluator");
  cv::Mat dec(prob.size(), CV_8U);
  for (int y = 0; y < prob.rows; ++y) {
    const float* p = prob.ptr<float>(y);
    std::uint8_t* d = dec.ptr<std::uint8_t>(y);
    for (int x = 0; x < prob.cols; ++x) {
      if (std::isnan(p[x])) fail(ErrorCategory::InvalidArgument, "ORFD evaluator: NaN probability at ({}, {})", x, y);
      d[x] = p[x] > threshold_;
    }
  }
  if (dec.size() != gt.road.size()) cv::resize(dec, dec, gt.road.size(), 0, 0, cv::INTER_NEAREST);
  for (int y = 0; y < dec.rows; ++y) {
    const std::uint8_t* d = dec.ptr<std::uint8_t>(y);
    const std::uint8_t* r = gt.road.ptr<std::uint8_t>(y);
    const std::uint8_t* v = gt.valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < dec.cols; ++x) {
      if (!v[x]) continue;
      if (r[x])
        (d[x] ? tp_ : fn_)++;
      else
        (d[x] ? fp_ : tn_)++;
    }
  }
  ++images_;
}

ProbabilityComparison compare_probabilities(const cv::Mat& a, const cv::Mat& b, float threshold) {
  if (a.empty() || a.type() != CV_32F || b.type() != CV_32F || a.size() != b.size())
    fail(ErrorCategory::InvalidArgument, "compare_probabilities: expected two CV_32F maps of one size ({}x{} vs {}x{})",
         a.cols, a.rows, b.cols, b.rows);
  ProbabilityComparison c;
  double sum = 0;
  for (int y = 0; y < a.rows; ++y) {
    const float* pa = a.ptr<float>(y);
    const float* pb = b.ptr<float>(y);
    for (int x = 0; x < a.cols; ++x) {
      const double d = std::fabs(double(pa[x]) - double(pb[x]));
      if (std::isnan(d)) fail(ErrorCategory::InvalidArgument, "compare_probabilities: NaN at ({}, {})", x, y);
      c.max_abs_diff = std::max(c.max_abs_diff, d);
      sum += d;
      c.disagreements += (pa[x] > threshold) != (pb[x] > threshold);
    }
  }
  c.pixels = static_cast<std::uint64_t>(a.total());
  c.mean_abs_diff = sum / static_cast<double>(c.pixels);
  c.decision_agreement = 1.0 - static_cast<double>(c.disagreements) / static_cast<double>(c.pixels);
  return c;
}

}  // namespace vilrt::pipeline
