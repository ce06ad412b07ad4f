// vilrt/pipeline/adi.h — PointCloud-to-ADI (altitude difference image), per the LiteViLNet paper.
//
// Stages (each public so it can be tested against the equations):
//   project_to_sparse_height -> interpolate_heights (21x21 IDW) -> altitude_gradient (7x7)
//   -> normalize_gradient (b = 20(a - min), sqrt, Gaussian sigma 2, clip [0,1]).
// compute_adi runs all of them at camera resolution; adi_to_tensor resizes to the network input.
// Ownership: the free functions return new cv::Mat buffers; AdiComputer owns its buffers and hands
// out references into them. Thread-safety: free functions are reentrant; each call may
// use up to AdiOptions::num_threads worker threads of its own (no global state is changed).
// Failure modes: vilrt::Error (InvalidArgument) for bad options, empty image size or non-finite
// point coordinates (message gives the point index).
#pragma once

#include <memory>
#include <span>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/lidar.h"
#include "vilrt/pipeline/tensor.h"

namespace vilrt::pipeline {

struct AdiOptions {
  double min_forward_m = 5.0;   // keep Velodyne points with x >= this
  int interp_radius = 10;       // IDW window (2r+1)^2 = 21x21
  int grad_radius = 3;          // gradient window (2r+1)^2 = 7x7
  double gain = 20.0;           // b = gain * (a - min a)
  double gaussian_sigma = 2.0;  // Gaussian kernel size 2*ceil(3 sigma)+1, BORDER_REFLECT_101
  int num_threads = 2;          // worker threads per call; 0 = std::thread::hardware_concurrency()
};

// Sparse height image z_p (CV_32F, Velodyne z of the kept point, 0 elsewhere) and mask m_p
// (CV_8U, 1 where a point landed).
struct SparseHeight {
  cv::Mat z;
  cv::Mat mask;
  int points_in = 0;          // points given
  int dropped_near = 0;       // x < min_forward_m
  int dropped_behind = 0;     // projected depth <= 0
  int dropped_outside = 0;    // rounded pixel outside the image
  int pixels_observed = 0;    // pixels with m_p = 1
};

// Projects with `velo_to_image` (3x4, e.g. KittiCalib::velo_to_image()): pixel = round(u), round(v)
// (std::round, half away from zero), 0-based; per pixel the point with the smallest Euclidean
// range sqrt(x^2+y^2+z^2) is kept, ties keep the earlier point.
SparseHeight project_to_sparse_height(std::span<const LidarPoint> points,
                                      const Eigen::Matrix<double, 3, 4>& velo_to_image,
                                      cv::Size image_size, const AdiOptions& options = {});

// z~ (CV_32F) and updated validity m~ (CV_8U 0/1).
struct DenseHeight {
  cv::Mat z;
  cv::Mat valid;
};
DenseHeight interpolate_heights(const SparseHeight& sparse, const AdiOptions& options = {});

// a_p (CV_32F): mean over valid q in the 7x7 window of sqrt(gx^2 + gy^2); 0 where m~_p = 0.
cv::Mat altitude_gradient(const DenseHeight& dense, const AdiOptions& options = {});

// A (CV_32F in [0,1]) from a_p; all zero when no a_p > 0.
cv::Mat normalize_gradient(const cv::Mat& a, const AdiOptions& options = {});

// Whole ADI at camera resolution (CV_32F, [0,1]). One-shot: allocates every buffer; for a stream
// of frames use AdiComputer, which reuses them (fresh memory costs page faults every frame).
cv::Mat compute_adi(std::span<const LidarPoint> points, const KittiCalib& calib, cv::Size image_size,
                    const AdiOptions& options = {});

// Reusable ADI computation: keeps every intermediate buffer between calls. Not thread-safe (one
// per stream/thread). The returned references point into the computer and are overwritten by the
// next compute() — clone() what must outlive it.
class AdiComputer {
 public:
  struct Buffers;
  explicit AdiComputer(AdiOptions options = {});
  ~AdiComputer();
  AdiComputer(AdiComputer&&) noexcept;
  AdiComputer& operator=(AdiComputer&&) noexcept;

  const cv::Mat& compute(std::span<const LidarPoint> points, const KittiCalib& calib, cv::Size image_size);
  const cv::Mat& compute(std::span<const LidarPoint> points, const Eigen::Matrix<double, 3, 4>& velo_to_image,
                         cv::Size image_size);
  // Intermediates of the last compute().
  const SparseHeight& sparse() const;
  const DenseHeight& dense() const;
  const cv::Mat& gradient() const;
  const AdiOptions& options() const { return options_; }

 private:
  AdiOptions options_;
  std::unique_ptr<Buffers> b_;
};

// Network input: bilinear resize of the camera-resolution ADI to `input_size` (skipped when equal),
// replicated to 3 channels, (A - mean[c]) / stddev[c].
PlanarTensor adi_to_tensor(const cv::Mat& adi, cv::Size input_size,
                           const ChannelNormalization& norm = ChannelNormalization::imagenet());

}  // namespace vilrt::pipeline
