#include "vilrt/pipeline/postprocess.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

void check_prob(const cv::Mat& p, const char* what) {
  if (p.empty() || p.type() != CV_32F) fail(ErrorCategory::InvalidArgument, "{}: expected a non-empty CV_32F map", what);
}

void check_size(cv::Size s, const char* what) {
  if (s.width <= 0 || s.height <= 0) fail(ErrorCategory::InvalidArgument, "{}: size {}x{} is empty", what, s.width, s.height);
}

inline float stable_sigmoid(float v) {
  if (v >= 0) return 1.0f / (1.0f + std::exp(-v));
  const float e = std::exp(v);
  return e / (1.0f + e);
}

}  // namespace

cv::Mat sigmoid_probabilities(std::span<const float> logits, int height, int width) {
  if (height <= 0 || width <= 0 || logits.size() != static_cast<std::size_t>(height) * width)
    fail(ErrorCategory::InvalidArgument, "sigmoid: {} logits do not form a {}x{} map", logits.size(), height, width);
  cv::Mat p(height, width, CV_32F);
  float* o = p.ptr<float>();
  for (std::size_t i = 0; i < logits.size(); ++i) o[i] = stable_sigmoid(logits[i]);
  return p;
}

cv::Mat sigmoid_probabilities(const cv::Mat& logits) {
  check_prob(logits, "sigmoid");
  cv::Mat c = logits.isContinuous() ? logits : logits.clone();
  return sigmoid_probabilities(std::span<const float>(c.ptr<float>(), c.total()), c.rows, c.cols);
}

cv::Mat resize_probability(const cv::Mat& prob, cv::Size size) {
  check_prob(prob, "resize_probability");
  check_size(size, "resize_probability");
  if (prob.size() == size) return prob.clone();
  cv::Mat r;
  cv::resize(prob, r, size, 0, 0, cv::INTER_LINEAR);
  return r;
}

cv::Mat road_mask(const cv::Mat& prob, cv::Size camera_size, float threshold) {
  check_prob(prob, "road_mask");
  check_size(camera_size, "road_mask");
  cv::Mat m(prob.size(), CV_8U);
  for (int y = 0; y < prob.rows; ++y) {
    const float* p = prob.ptr<float>(y);
    std::uint8_t* o = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < prob.cols; ++x) o[x] = p[x] > threshold ? 255 : 0;
  }
  if (m.size() != camera_size) cv::resize(m, m, camera_size, 0, 0, cv::INTER_NEAREST);
  return m;
}

cv::Mat confidence_heatmap(const cv::Mat& prob, cv::Size camera_size, int colormap) {
  cv::Mat p = resize_probability(prob, camera_size);
  cv::Mat u8;
  p.convertTo(u8, CV_8U, 255.0);  // saturating round
  cv::Mat out;
  cv::applyColorMap(u8, out, colormap);
  return out;
}

cv::Mat overlay_mask(const cv::Mat& bgr, const cv::Mat& mask, const OverlayOptions& options) {
  if (bgr.empty() || bgr.type() != CV_8UC3) fail(ErrorCategory::InvalidArgument, "overlay: expected an 8-bit BGR image");
  if (mask.type() != CV_8U || mask.size() != bgr.size())
    fail(ErrorCategory::InvalidArgument, "overlay: mask {}x{} (CV_8U expected) does not match image {}x{}", mask.cols,
         mask.rows, bgr.cols, bgr.rows);
  if (!(options.alpha >= 0 && options.alpha <= 1)) fail(ErrorCategory::InvalidArgument, "overlay: alpha must be in [0,1]");
  cv::Mat out = bgr.clone();
  const double a = options.alpha;
  for (int y = 0; y < out.rows; ++y) {
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) {
      if (!m[x]) continue;
      for (int c = 0; c < 3; ++c) o[x][c] = cv::saturate_cast<std::uint8_t>((1 - a) * o[x][c] + a * options.tint_bgr[c]);
    }
  }
  return out;
}

void write_png(const std::filesystem::path& path, const cv::Mat& image) {
  if (image.empty()) fail(ErrorCategory::InvalidArgument, "write_png '{}': image is empty", path.string());
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image);
  } catch (const cv::Exception& e) {
    fail(ErrorCategory::Io, "write_png '{}': {}", path.string(), e.what());
  }
  if (!ok) fail(ErrorCategory::Io, "write_png '{}': cannot write (missing directory or no permission?)", path.string());
}

void write_probability_png(const std::filesystem::path& path, const cv::Mat& prob) {
  check_prob(prob, "write_probability_png");
  cv::Mat u8;
  prob.convertTo(u8, CV_8U, 255.0);
  write_png(path, u8);
}

}  // namespace vilrt::pipeline
