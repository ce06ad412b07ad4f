// vilrt/pipeline/tensor.h — planar (CHW) float32 network input and per-channel normalisation.
//
// Ownership: PlanarTensor owns its data (std::vector). Thread-safety: value types, no shared state.
// Failure modes: none here; producers throw vilrt::Error on bad input.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace vilrt::pipeline {

// One image as C planes of H x W float32, row-major inside each plane (batch 1, NCHW with N = 1).
struct PlanarTensor {
  int channels = 0;
  int height = 0;
  int width = 0;
  std::vector<float> data;  // channels * height * width values

  std::size_t plane_size() const { return static_cast<std::size_t>(height) * width; }
  float* plane(int c) { return data.data() + c * plane_size(); }
  const float* plane(int c) const { return data.data() + c * plane_size(); }
  float at(int c, int y, int x) const { return data[c * plane_size() + static_cast<std::size_t>(y) * width + x]; }
};

// out_c = (in_c - mean[c]) / stddev[c], applied after scaling to [0, 1].
struct ChannelNormalization {
  std::array<float, 3> mean{0.485f, 0.456f, 0.406f};    // ImageNet defaults
  std::array<float, 3> stddev{0.229f, 0.224f, 0.225f};  // ImageNet defaults

  static ChannelNormalization imagenet() { return {}; }
  static ChannelNormalization identity() { return {{0.f, 0.f, 0.f}, {1.f, 1.f, 1.f}}; }
};

}  // namespace vilrt::pipeline
