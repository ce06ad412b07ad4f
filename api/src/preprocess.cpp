#include "preprocess.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "vilrt/error.h"

namespace vilrt::detail {
namespace {

void check_dst(std::span<float> dst, cv::Size size, const char* what) {
  const size_t need = size_t(3) * size_t(size.width) * size_t(size.height);
  if (dst.size() != need)
    fail(ErrorCategory::Internal, "{}: destination holds {} floats, 3x{}x{} needs {}", what, dst.size(), size.height,
         size.width, need);
}

}  // namespace

void fill_rgb(const cv::Mat& bgr, cv::Size input_size, const pipeline::ChannelNormalization& norm, RgbScratch& s,
              std::span<float> dst) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    fail(ErrorCategory::InvalidArgument, "frame image: expected a non-empty 8-bit 3-channel BGR image");
  check_dst(dst, input_size, "rgb input");
  // Bilinear resize works per channel, so resizing BGR and reading the channels reversed is the
  // same as pipeline::rgb_to_tensor's BGR->RGB conversion followed by the resize.
  const cv::Mat* src = &bgr;
  if (bgr.size() != input_size) {
    cv::resize(bgr, s.resized, input_size, 0, 0, cv::INTER_LINEAR);
    src = &s.resized;
  }
  src->convertTo(s.f32, CV_32FC3, 1.0 / 255.0);
  float scale[3], shift[3];
  for (int c = 0; c < 3; ++c) {
    scale[c] = 1.0f / norm.stddev[c];
    shift[c] = norm.mean[c];
  }
  const size_t plane = size_t(input_size.width) * size_t(input_size.height);
  float* p0 = dst.data();
  float* p1 = p0 + plane;
  float* p2 = p1 + plane;
  for (int y = 0; y < s.f32.rows; ++y) {
    const cv::Vec3f* r = s.f32.ptr<cv::Vec3f>(y);
    const size_t off = size_t(y) * size_t(input_size.width);
    for (int x = 0; x < s.f32.cols; ++x) {
      p0[off + x] = (r[x][2] - shift[0]) * scale[0];  // R
      p1[off + x] = (r[x][1] - shift[1]) * scale[1];  // G
      p2[off + x] = (r[x][0] - shift[2]) * scale[2];  // B
    }
  }
}

void fill_adi(const cv::Mat& adi, cv::Size input_size, const pipeline::ChannelNormalization& norm, AdiScratch& s,
              std::span<float> dst) {
  if (adi.empty() || adi.type() != CV_32F) fail(ErrorCategory::Internal, "geo input: expected a CV_32F ADI");
  check_dst(dst, input_size, "geo input");
  const cv::Mat* r = &adi;
  if (adi.size() != input_size) {
    cv::resize(adi, s.resized, input_size, 0, 0, cv::INTER_LINEAR);
    r = &s.resized;
  }
  float* out = dst.data();
  for (int c = 0; c < 3; ++c) {
    const float mean = norm.mean[c], inv = 1.0f / norm.stddev[c];
    for (int y = 0; y < r->rows; ++y) {
      const float* row = r->ptr<float>(y);
      for (int x = 0; x < r->cols; ++x) *out++ = (row[x] - mean) * inv;
    }
  }
}

void fill_depth3(const cv::Mat& depth_mm, cv::Size input_size, const pipeline::Depth3Options& opt,
                 const pipeline::ChannelNormalization* norm, DepthScratch& s, std::span<float> dst) {
  if (depth_mm.empty() || depth_mm.channels() != 1 || (depth_mm.depth() != CV_16U && depth_mm.depth() != CV_32F))
    fail(ErrorCategory::InvalidArgument, "frame depth: expected a non-empty single-channel CV_16U or CV_32F depth in mm");
  if (!(opt.max_depth_mm > 0)) fail(ErrorCategory::InvalidArgument, "depth3: max_depth_mm must be > 0");
  check_dst(dst, input_size, "geo input");
  const cv::Mat* d = &depth_mm;
  if (depth_mm.size() != input_size) {
    cv::resize(depth_mm, s.resized, input_size, 0, 0, cv::INTER_NEAREST);
    d = &s.resized;
  }
  const double maxd = opt.max_depth_mm;
  const size_t plane = size_t(input_size.width) * size_t(input_size.height);
  float* p[3] = {dst.data(), dst.data() + plane, dst.data() + 2 * plane};
  const bool u16 = d->depth() == CV_16U;
  for (int y = 0; y < d->rows; ++y) {
    const size_t off = size_t(y) * size_t(input_size.width);
    for (int x = 0; x < d->cols; ++x) {
      double v = u16 ? double(d->at<uint16_t>(y, x)) : double(d->at<float>(y, x));
      if (!std::isfinite(v)) v = 0;  // no data
      const double dn = std::clamp(v, 0.0, maxd) / maxd;
      const double mk = (v > 0 && v < maxd) ? 1.0 : 0.0;
      const double inv = mk * (1.0 - dn);
      p[0][off + x] = static_cast<float>(2 * dn - 1);
      p[1][off + x] = static_cast<float>(2 * mk - 1);
      p[2][off + x] = static_cast<float>(2 * inv - 1);
    }
  }
  if (norm)
    for (int c = 0; c < 3; ++c) {
      const float mean = norm->mean[c], inv = 1.0f / norm->stddev[c];
      for (size_t i = 0; i < plane; ++i) p[c][i] = (p[c][i] - mean) * inv;
    }
}

}  // namespace vilrt::detail
