// Internal: network inputs written into caller memory (the context's input buffers) with reused
// scratch images. Each function gives exactly what pipeline/'s rgb_to_tensor, adi_to_tensor and
// depth3_to_tensor return (tests/robot checks it), without allocating a tensor per frame.
#pragma once

#include <span>

#include <opencv2/core.hpp>

#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/tensor.h"

namespace vilrt::detail {

struct RgbScratch {
  cv::Mat resized, f32;
};
// bgr CV_8UC3 -> 3 planes (R, G, B) of input_size, (x/255 - mean) / std.
void fill_rgb(const cv::Mat& bgr, cv::Size input_size, const pipeline::ChannelNormalization& norm, RgbScratch& s,
              std::span<float> dst);

struct AdiScratch {
  cv::Mat resized;
};
// ADI CV_32F (camera resolution) -> bilinear to input_size, replicated to 3 planes, normalised.
void fill_adi(const cv::Mat& adi, cv::Size input_size, const pipeline::ChannelNormalization& norm, AdiScratch& s,
              std::span<float> dst);

struct DepthScratch {
  cv::Mat resized;
};
// depth (CV_16U / CV_32F mm) -> nearest to input_size -> depth3 planes [D_n, M, M(1 - D_n)] in [-1, 1],
// then (x - mean) / std unless `norm` is null.
void fill_depth3(const cv::Mat& depth_mm, cv::Size input_size, const pipeline::Depth3Options& opt,
                 const pipeline::ChannelNormalization* norm, DepthScratch& s, std::span<float> dst);

}  // namespace vilrt::detail
