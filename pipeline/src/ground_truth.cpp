#include "vilrt/pipeline/ground_truth.h"

#include <opencv2/imgcodecs.hpp>

#include "internal.h"

namespace vilrt::pipeline {

RoadGroundTruth decode_kitti_road_gt(const cv::Mat& bgr, std::string_view source) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    fail(ErrorCategory::Io, "KITTI gt '{}': expected an 8-bit 3-channel colour image", source);
  RoadGroundTruth gt;
  gt.road = cv::Mat::zeros(bgr.size(), CV_8U);
  gt.valid = cv::Mat::zeros(bgr.size(), CV_8U);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
    std::uint8_t* r = gt.road.ptr<std::uint8_t>(y);
    std::uint8_t* v = gt.valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      r[x] = p[x][0] > 0;  // blue
      v[x] = p[x][2] > 0;  // red
    }
  }
  return gt;
}

RoadGroundTruth read_kitti_road_gt(const std::filesystem::path& path) {
  cv::Mat m = detail::imread_checked(path, cv::IMREAD_UNCHANGED, "KITTI gt");
  if (m.depth() != CV_8U || m.channels() != 3)
    fail(ErrorCategory::Io, "KITTI gt '{}': expected an 8-bit RGB PNG, got depth code {} with {} channel(s)", path.string(),
         m.depth(), m.channels());
  return decode_kitti_road_gt(m, path.string());
}

RoadGroundTruth read_orfd_gt(const std::filesystem::path& path) {
  cv::Mat m = detail::imread_checked(path, cv::IMREAD_UNCHANGED, "ORFD gt");
  if (m.depth() != CV_8U)
    fail(ErrorCategory::Io, "ORFD gt '{}': expected an 8-bit image, got depth code {}", path.string(), m.depth());
  cv::Mat ch;
  if (m.channels() == 1)
    ch = m;
  else
    cv::extractChannel(m, ch, 0);
  RoadGroundTruth gt;
  gt.road = ch > 200;
  gt.road /= 255;
  gt.valid = cv::Mat::ones(m.size(), CV_8U);
  return gt;
}

}  // namespace vilrt::pipeline
