// vilrt/api/pipeline.h — Pipeline: camera image + LiDAR scan (or depth) -> drivable-area mask,
// confidence, centre path, drive command and a latency breakdown, on one compiled plan.
//
//   auto pipe = vilrt::Pipeline::open("litevilnet.plan");           // or Pipeline(engine, options)
//   vilrt::Frame f;
//   f.bgr = image;                                                  // CV_8UC3, camera resolution
//   f.points = scan;  f.velo_to_image = calib.velo_to_image();      // LiDAR -> ADI
//   f.camera = vilrt::pipeline::CameraIntrinsics::from_kitti(calib); // for pure pursuit
//   vilrt::Result r = pipe.process(f);   // r.mask, r.prob, r.path, r.command, r.latency
//
// Per frame: the geometry input (ADI at camera resolution through a reused AdiComputer, or depth3)
// and the RGB input are resized to the plan's input size (H x W of its "rgb" input) and written
// straight into the execution context's input buffers; the model runs; the logits become
// probabilities at network resolution, then mask / probability / heatmap at camera resolution;
// the centre path and the pure-pursuit command are taken on the camera-resolution mask.
// Normalisation: rgb uses the plan's input mean/std (IoTensor::mean/std; the built-in model
// records ImageNet's), else ImageNet. geo uses the plan's mean/std when it has them, else for ADI
// the pipeline default (ImageNet, docs/pipeline.md) and for depth3 none (already in [-1, 1]).
// PipelineOptions::rgb_norm / geo_norm override both.
//
// Ownership: a Pipeline shares its Engine (shared_ptr) and owns one ExecutionContext, one
// AdiComputer and the scratch images, all reused between frames. Frame views are borrowed until
// process() returns. process(frame, out) writes into out's matrices in place (clone() what must
// outlive the next call); process(frame) returns fresh ones.
// Thread-safety: one Pipeline per thread/stream (like an ExecutionContext); several Pipelines may
// share one Engine and run concurrently.
// Failure (vilrt::Error): construction — InvalidArgument when the plan lacks the rgb/geo inputs or
// the logits output (listing what it has) or their shapes are not 1x3xHxW / 1x1xHxW; process —
// InvalidArgument for an empty or non-8-bit-3-channel image, a frame without the geometry the
// options ask for, LiDAR points without a projection, a non-finite point (its index); Device from
// the runtime. A failed process() leaves the Pipeline usable for the next frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vilrt/api/latency.h"
#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/lidar.h"
#include "vilrt/pipeline/path.h"
#include "vilrt/pipeline/tensor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {

enum class GeometryKind : uint8_t {
  Auto,    // from the frame: LiDAR (velo_to_image set) -> ADI, else depth -> depth3
  Adi,     // altitude difference image from a LiDAR scan (the paper's KITTI input)
  Depth3,  // [D_n, M, inverse depth] from a depth image (depth cameras, ORFD dense depth)
};
const char* to_string(GeometryKind g) noexcept;

// One synchronised sensor frame. Views: nothing is copied.
struct Frame {
  cv::Mat bgr;  // CV_8UC3 (OpenCV BGR), camera resolution — required
  // LiDAR: the scan (Velodyne frame) and the Velodyne -> image projection (KittiCalib::velo_to_image()).
  // An empty scan with a projection gives an all-zero ADI (no geometry).
  std::span<const pipeline::LidarPoint> points;
  std::optional<Eigen::Matrix<double, 3, 4>> velo_to_image;
  // Depth: CV_32F or CV_16U millimetres (0 / non-finite = no data), the camera's size.
  cv::Mat depth_mm;
  // Intrinsics of the camera image for pure pursuit; else PipelineOptions::camera; else no command.
  std::optional<pipeline::CameraIntrinsics> camera;
  // No sensor geometry at all: the geo input is what an empty sensor gives (ADI all zero, or
  // depth3 "no data" everywhere). An ablation for frames without LiDAR/depth, not the paper's setting.
  bool empty_geometry = false;

  bool has_lidar() const { return velo_to_image.has_value(); }
  bool has_depth() const { return !depth_mm.empty(); }
};

struct PipelineOptions {
  GeometryKind geometry = GeometryKind::Auto;
  pipeline::AdiOptions adi;        // ADI parameters (paper defaults); adi.num_threads workers
  pipeline::Depth3Options depth3;  // max depth 12 m
  std::optional<pipeline::ChannelNormalization> rgb_norm;  // default: plan mean/std, else ImageNet
  std::optional<pipeline::ChannelNormalization> geo_norm;  // default: plan, else ADI ImageNet / depth3 identity
  float threshold = 0.5f;          // road where p > threshold (network resolution, as ORFD evaluates)
  bool heatmap = true;             // fill Result::heatmap
  int heatmap_colormap = 2;        // cv::COLORMAP_JET
  bool path = true;                // centre path + pure pursuit
  pipeline::PathOptions path_options;
  pipeline::PurePursuitOptions pursuit;
  std::optional<pipeline::CameraIntrinsics> camera;  // used when the frame has none
  std::string rgb_input = "rgb", geo_input = "geo", output = "logits";  // plan tensor names
};

struct Result {
  cv::Size camera_size, input_size;        // camera image; network input (W x H)
  GeometryKind geometry = GeometryKind::Auto;  // what was used (Adi or Depth3)
  cv::Mat prob_input;  // CV_32F road probability at network resolution (sigmoid of the logits)
  cv::Mat prob;        // CV_32F at camera resolution (bilinear)
  cv::Mat mask;        // CV_8U 0/255 at camera resolution: p > threshold at network resolution, nearest resize
  cv::Mat heatmap;     // BGR 8UC3 at camera resolution (round(255 p), colour map); empty unless options.heatmap
  pipeline::CenterPath path;
  pipeline::DriveCommand command;  // valid = false without intrinsics or without a path
  Latency latency;
  // Logits that are NaN or Inf (a sensor fault such as a NaN input pixel, or damaged weights; the
  // network propagates NaN as PyTorch does). Their pixels are not road in the mask; callers should
  // treat a non-zero count as a fault (`vilrt segment` warns).
  size_t nonfinite_logits = 0;
};

class Pipeline {
 public:
  Pipeline(std::shared_ptr<const rt::Engine> engine, PipelineOptions options = {});
  // Loads the plan with `engine` (profile forced on, so upload/download are measured).
  static Pipeline open(const std::filesystem::path& plan_file, PipelineOptions options = {},
                       rt::EngineOptions engine = {});
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;

  Result process(const Frame& frame);
  void process(const Frame& frame, Result& out);

  const rt::Engine& engine() const;
  std::shared_ptr<const rt::Engine> engine_ptr() const;
  const PipelineOptions& options() const;
  cv::Size input_size() const;  // W x H of the plan's rgb input
  const pipeline::ChannelNormalization& rgb_norm() const;
  // Normalisation of the geo input for a geometry kind (Adi or Depth3), and where it came from
  // ("plan", "options", "pipeline default (ImageNet)", "none").
  const pipeline::ChannelNormalization& geo_norm(GeometryKind g) const;
  std::string geo_norm_source(GeometryKind g) const;
  // Effective configuration, multi-line (plan, backend, input size, normalisation, thresholds).
  std::string describe() const;

  // Of the last process(): the network input exactly as the model saw it (1x3xHxW planar FP32).
  std::span<const float> last_input(std::string_view name) const;
  // Of the last LiDAR frame: the ADI at camera resolution (CV_32F in [0, 1]), valid until the next
  // process(); empty when the last frame was not LiDAR.
  const cv::Mat& last_adi() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs `warmup` + `iterations` process() calls on one frame and returns the latencies of the timed
// ones (the end-to-end timing hook of `vilrt bench --end-to-end`; summarize() them).
std::vector<Latency> time_end_to_end(Pipeline& pipeline, const Frame& frame, int warmup, int iterations);

}  // namespace vilrt
