// vilrt/api/eval.h — the dataset driver of `vilrt eval`: find the frames of a KITTI-road or ORFD style
// folder, get a road probability per frame from any source, accumulate the paper's metrics.
//
// Layouts (file stems pair the files up):
//   KITTI road (devkit): image_2/<cat>_<n>.png, gt_image_2/<cat>_road_<n>.png, calib/<cat>_<n>.txt,
//                        geometry velodyne/<cat>_<n>.bin (ADI) or depth_u16/<cat>_<n>.png (depth3)
//   ORFD:                image_data/<ts>.png, gt_image/<ts>_fillcolor.png, calib/<ts>.txt,
//                        geometry dense_depth/<ts>.png (depth3)
// Metrics (pipeline/metrics.h): KITTI — the probability is resized bilinearly to the ground truth,
// pixel counts are accumulated over the whole set at 101 thresholds -> MaxF, PRE, REC, AP and IoU
// at the MaxF threshold; ORFD — road where p > 0.5 at the prediction's resolution, nearest resize
// to the ground truth, one confusion matrix -> F, PRE, REC, IoU.
// The model is not part of the accumulation: evaluate() takes a ProbabilityFn, so the metric path
// is tested with hand-made probabilities and the CLI passes a Pipeline.
// Ownership: value types. Thread-safety: free functions; the callbacks run on the calling thread.
// Failure (vilrt::Error): scan — Io when the folder or its image folder is missing, InvalidArgument
// for an unknown protocol, no frame left to evaluate (the notes say why each was left out);
// evaluate — whatever loading a frame or its ground truth throws (naming the file), InvalidArgument
// when a probability is not CV_32F or contains NaN.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vilrt/api/frame_io.h"
#include "vilrt/pipeline/metrics.h"

namespace vilrt {

enum class Protocol : uint8_t { Kitti, Orfd };
const char* to_string(Protocol p) noexcept;
Protocol parse_protocol(const std::string& s);  // "kitti" / "orfd"

struct EvalSample {
  FrameFiles files;
  std::filesystem::path gt;  // empty when the frame has none
};

struct ScanOptions {
  bool require_gt = true;            // leave frames without ground truth out (else keep them, gt empty)
  GeometryKind geometry = GeometryKind::Auto;  // Auto: LiDAR when present, else depth
  bool allow_missing_geometry = false;  // keep frames without LiDAR/depth (evaluated with empty geometry)
};

struct DatasetScan {
  Protocol protocol = Protocol::Kitti;
  std::vector<EvalSample> samples;
  std::vector<std::string> notes;  // one line per frame left out, and why
};
DatasetScan scan_dataset(const std::filesystem::path& dir, Protocol protocol, const ScanOptions& options = {});

// Road probability (CV_32F, [0, 1]) for one loaded frame, at any resolution.
using ProbabilityFn = std::function<cv::Mat(const EvalSample& sample, const LoadedFrame& frame)>;
// Called after each frame: frames done, total, the frame's id.
using ProgressFn = std::function<void(int done, int total, const std::string& id)>;

struct EvalReport {
  Protocol protocol = Protocol::Kitti;
  int frames = 0;
  pipeline::KittiRoadScores kitti;  // Protocol::Kitti
  pipeline::ConfusionScores orfd;   // Protocol::Orfd
};
EvalReport evaluate(const std::vector<EvalSample>& samples, Protocol protocol, const ProbabilityFn& probability,
                    const ProgressFn& progress = {});
// Human-readable metrics (percent, as the paper's tables) plus the underlying counts.
std::string format_report(const EvalReport& r);

// Agreement of two probability sources (e.g. an FP16 and an FP32 plan) on the same frames: road
// decisions p > threshold compared pixel by pixel (maps of one frame must have one size).
struct CompareReport {
  int frames = 0;
  float threshold = 0.5f;
  uint64_t pixels = 0, disagreements = 0;
  double decision_agreement = 1.0;
  double max_abs_diff = 0, mean_abs_diff = 0;
  double worst_frame_agreement = 1.0;
  std::string worst_frame;
};
CompareReport compare(const std::vector<EvalSample>& samples, const ProbabilityFn& a, const ProbabilityFn& b,
                      float threshold = 0.5f, const ProgressFn& progress = {});
std::string format_compare(const CompareReport& r);

}  // namespace vilrt
