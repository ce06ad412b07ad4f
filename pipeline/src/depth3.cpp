#include "vilrt/pipeline/depth3.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

cv::Mat read_u16(const std::filesystem::path& path, const char* what) {
  cv::Mat m = detail::imread_checked(path, cv::IMREAD_UNCHANGED, what);
  if (m.depth() != CV_16U || m.channels() != 1)
    fail(ErrorCategory::Io, "{} '{}': expected a 16-bit single-channel PNG, got {}-bit with {} channel(s)", what,
         path.string(), m.depth() == CV_8U ? 8 : (m.depth() == CV_16U ? 16 : static_cast<int>(m.elemSize1() * 8)),
         m.channels());
  return m;
}

float depth_value(const cv::Mat& d, int y, int x) {
  return d.depth() == CV_16U ? static_cast<float>(d.at<std::uint16_t>(y, x)) : d.at<float>(y, x);
}

void check_depth(const cv::Mat& d) {
  if (d.empty() || d.channels() != 1 || (d.depth() != CV_16U && d.depth() != CV_32F))
    fail(ErrorCategory::InvalidArgument, "depth3: expected a non-empty single-channel CV_16U or CV_32F depth in mm");
}

}  // namespace

cv::Mat read_kitti_depth_u16(const std::filesystem::path& path) {
  cv::Mat m = read_u16(path, "depth_u16");
  cv::Mat out;
  m.convertTo(out, CV_32F);
  return out;
}

cv::Mat read_orfd_dense_depth(const std::filesystem::path& path) {
  cv::Mat m = read_u16(path, "dense_depth");
  cv::Mat out;
  m.convertTo(out, CV_32F, 1000.0 / 256.0);
  return out;
}

cv::Mat encode_depth3(const cv::Mat& depth_mm, const Depth3Options& options) {
  check_depth(depth_mm);
  if (!(options.max_depth_mm > 0)) fail(ErrorCategory::InvalidArgument, "depth3: max_depth_mm must be > 0");
  const double maxd = options.max_depth_mm;
  cv::Mat out(depth_mm.size(), CV_32FC3);
  for (int y = 0; y < depth_mm.rows; ++y) {
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < depth_mm.cols; ++x) {
      double d = depth_value(depth_mm, y, x);
      if (!std::isfinite(d)) d = 0;  // no data
      const double dn = std::clamp(d, 0.0, maxd) / maxd;
      const double mk = (d > 0 && d < maxd) ? 1.0 : 0.0;
      const double inv = mk * (1.0 - dn);
      o[x] = cv::Vec3f(static_cast<float>(2 * dn - 1), static_cast<float>(2 * mk - 1), static_cast<float>(2 * inv - 1));
    }
  }
  return out;
}

PlanarTensor depth3_to_tensor(const cv::Mat& depth_mm, cv::Size input_size, const Depth3Options& options) {
  check_depth(depth_mm);
  if (input_size.width <= 0 || input_size.height <= 0)
    fail(ErrorCategory::InvalidArgument, "depth3: input size {}x{} is empty", input_size.width, input_size.height);
  cv::Mat d = depth_mm;
  if (d.size() != input_size) cv::resize(depth_mm, d, input_size, 0, 0, cv::INTER_NEAREST);
  cv::Mat e = encode_depth3(d, options);
  PlanarTensor t;
  t.channels = 3;
  t.height = input_size.height;
  t.width = input_size.width;
  t.data.resize(3 * t.plane_size());
  for (int y = 0; y < e.rows; ++y) {
    const cv::Vec3f* r = e.ptr<cv::Vec3f>(y);
    for (int x = 0; x < e.cols; ++x)
      for (int c = 0; c < 3; ++c) t.plane(c)[static_cast<std::size_t>(y) * t.width + x] = r[x][c];
  }
  return t;
}

}  // namespace vilrt::pipeline
