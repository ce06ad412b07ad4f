// vilrt/pipeline/ground_truth.h — ground-truth readers for KITTI road and ORFD.
//
// Ownership: returns new buffers. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error (Io) naming the file when it is missing, not decodable or not an
// 8-bit image.
#pragma once

#include <filesystem>
#include <string_view>

#include <opencv2/core.hpp>

namespace vilrt::pipeline {

// road: CV_8U 1 = road, 0 = not road; valid: CV_8U 1 = evaluated, 0 = don't care.
struct RoadGroundTruth {
  cv::Mat road;
  cv::Mat valid;
};

// KITTI gt_image_2: as the devkit's getGroundTruth, road = blue channel > 0, valid = red channel > 0
// (magenta = road, red = not road, black = don't care).
RoadGroundTruth read_kitti_road_gt(const std::filesystem::path& path);
RoadGroundTruth decode_kitti_road_gt(const cv::Mat& bgr, std::string_view source);

// ORFD gt_image/*_fillcolor.png: traversable where the (first, if colour) channel > 200
// (255 = traversable, 0 = not); every pixel valid.
RoadGroundTruth read_orfd_gt(const std::filesystem::path& path);

}  // namespace vilrt::pipeline
