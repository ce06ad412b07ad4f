// vilrt/pipeline/image.h — camera image reading and RGB network input.
//
// Ownership: returns new buffers. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error (Io) naming the file when it is missing or not a decodable image;
// InvalidArgument for an empty or non-8-bit-3-channel matrix.
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

#include "vilrt/pipeline/tensor.h"

namespace vilrt::pipeline {

// 8-bit 3-channel image in OpenCV's BGR order (cv::imread IMREAD_COLOR).
cv::Mat read_image_bgr(const std::filesystem::path& path);

// BGR -> RGB, bilinear resize of the 8-bit image to `input_size` (skipped when equal), x/255,
// (x - mean)/stddev, planar CHW.
PlanarTensor rgb_to_tensor(const cv::Mat& bgr, cv::Size input_size,
                           const ChannelNormalization& norm = ChannelNormalization::imagenet());

}  // namespace vilrt::pipeline
