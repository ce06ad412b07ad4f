#include "vilrt/pipeline/image.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {

cv::Mat read_image_bgr(const std::filesystem::path& path) {
  return detail::imread_checked(path, cv::IMREAD_COLOR, "image");
}

PlanarTensor rgb_to_tensor(const cv::Mat& bgr, cv::Size input_size, const ChannelNormalization& norm) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    fail(ErrorCategory::InvalidArgument, "RGB tensor: expected a non-empty 8-bit 3-channel BGR image");
  if (input_size.width <= 0 || input_size.height <= 0)
    fail(ErrorCategory::InvalidArgument, "RGB tensor: input size {}x{} is empty", input_size.width, input_size.height);
  // Resize the 8-bit image (as cv2.resize on the uint8 frame in a Python loader), then scale.
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (rgb.size() != input_size) cv::resize(rgb, rgb, input_size, 0, 0, cv::INTER_LINEAR);
  cv::Mat f;
  rgb.convertTo(f, CV_32FC3, 1.0 / 255.0);
  PlanarTensor t;
  t.channels = 3;
  t.height = input_size.height;
  t.width = input_size.width;
  t.data.resize(3 * t.plane_size());
  float scale[3], shift[3];
  for (int c = 0; c < 3; ++c) {
    scale[c] = 1.0f / norm.stddev[c];
    shift[c] = norm.mean[c];
  }
  float* p0 = t.plane(0);
  float* p1 = t.plane(1);
  float* p2 = t.plane(2);
  for (int y = 0; y < f.rows; ++y) {
    const cv::Vec3f* r = f.ptr<cv::Vec3f>(y);
    const std::size_t off = static_cast<std::size_t>(y) * t.width;
    for (int x = 0; x < f.cols; ++x) {
      p0[off + x] = (r[x][0] - shift[0]) * scale[0];
      p1[off + x] = (r[x][1] - shift[1]) * scale[1];
      p2[off + x] = (r[x][2] - shift[2]) * scale[2];
    }
  }
  return t;
}

}  // namespace vilrt::pipeline
