// vilrt/pipeline/postprocess.h — logits -> probabilities, road mask, heatmap, overlay, PNG output.
//
// Images are OpenCV BGR 8UC3 (ready for write_png); masks are CV_8U with 0 / 255.
// Ownership: returns new buffers. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error — InvalidArgument for wrong sizes/types, Io (naming the file) when a
// PNG cannot be written.
#pragma once

#include <filesystem>
#include <span>

#include <opencv2/core.hpp>

namespace vilrt::pipeline {

// Numerically stable logistic sigmoid of an H x W logit map (one road logit per pixel) -> CV_32F.
cv::Mat sigmoid_probabilities(std::span<const float> logits, int height, int width);
cv::Mat sigmoid_probabilities(const cv::Mat& logits);  // CV_32F single channel

// Bilinear resize of a probability map (CV_32F) to `size`; returns a copy when the size matches.
cv::Mat resize_probability(const cv::Mat& prob, cv::Size size);

// Road decision p > threshold taken at the probability's own resolution, then nearest-neighbour
// resized to `camera_size` (the ORFD evaluator's convention). CV_8U 0 / 255.
cv::Mat road_mask(const cv::Mat& prob, cv::Size camera_size, float threshold = 0.5f);

// Confidence heatmap: bilinear resize to `camera_size`, round(255 p), cv::applyColorMap. BGR 8UC3.
cv::Mat confidence_heatmap(const cv::Mat& prob, cv::Size camera_size, int colormap = 2 /*cv::COLORMAP_JET*/);

struct OverlayOptions {
  cv::Scalar tint_bgr{0, 255, 0};  // green
  double alpha = 0.45;             // out = (1 - alpha) * image + alpha * tint on road pixels
};
// Road pixels of `mask` (CV_8U, non-zero = road, same size as the image) tinted over `bgr`.
cv::Mat overlay_mask(const cv::Mat& bgr, const cv::Mat& mask, const OverlayOptions& options = {});

// cv::imwrite to PNG; throws Io naming the file when it fails (e.g. missing directory).
void write_png(const std::filesystem::path& path, const cv::Mat& image);
// Probability (CV_32F in [0,1]) as an 8-bit PNG, round(255 p) (the KITTI devkit's format).
void write_probability_png(const std::filesystem::path& path, const cv::Mat& prob);

}  // namespace vilrt::pipeline
