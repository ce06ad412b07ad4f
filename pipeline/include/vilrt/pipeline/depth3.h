// vilrt/pipeline/depth3.h — depth-camera geometry input `depth3` and depth PNG readers.
//
// depth3 of a depth D in millimetres: channels [D_n, M, M(1 - D_n)], D_n = clip(D,0,max)/max,
// M = 1[0 < D < max], max = 12000 mm, each mapped to [-1, 1] by 2x - 1.
// Ownership: returns new buffers. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error (Io) naming the file when it is missing, not decodable or not a
// 16-bit single-channel PNG; InvalidArgument for an empty/ill-typed depth matrix.
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

#include "vilrt/pipeline/tensor.h"

namespace vilrt::pipeline {

struct Depth3Options {
  double max_depth_mm = 12000.0;
};

// KITTI `depth_u16` (16-bit, millimetres, 0 = no data) -> CV_32F millimetres.
cv::Mat read_kitti_depth_u16(const std::filesystem::path& path);
// ORFD `dense_depth` (16-bit, metres x 256, 0 = no data) -> CV_32F millimetres (v / 256 * 1000).
cv::Mat read_orfd_dense_depth(const std::filesystem::path& path);

// depth (CV_16U or CV_32F millimetres; non-finite counts as no data) -> CV_32FC3 in [-1, 1] with
// channel order [D_n, M, inverse depth].
cv::Mat encode_depth3(const cv::Mat& depth_mm, const Depth3Options& options = {});

// Network input: nearest-neighbour resize of the raw depth to `input_size` (so M stays binary and
// no depth is blended with "no data"), then encode_depth3, planar CHW.
PlanarTensor depth3_to_tensor(const cv::Mat& depth_mm, cv::Size input_size, const Depth3Options& options = {});

}  // namespace vilrt::pipeline
