// vilrt/api/frame_io.h — frames from files (KITTI image + velodyne + calib; depth PNG + calib) and the
// files `vilrt segment` writes (mask, heatmap, overlay, path, geometry visualisation, raw inputs).
//
// Ownership: LoadedFrame owns every buffer its frame() view points into (keep it alive while the
// Frame is used). Thread-safety: free functions, no shared state.
// Failure (vilrt::Error, Io naming the file and the problem): a missing / corrupt image, a .bin
// whose size is not a multiple of 16 bytes or with a NaN/Inf point, a calib file missing a key or
// with a non-numeric value, a depth PNG that is not 16-bit single-channel, a depth whose size
// differs from the image's; InvalidArgument for LiDAR without a calib file. Writers: Io naming the
// file (missing directory, no permission).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vilrt/api/pipeline.h"

namespace vilrt {

enum class DepthFormat : uint8_t {
  KittiU16,   // 16-bit PNG, millimetres (KITTI road depth_u16, SNE-RoadSeg)
  OrfdDense,  // 16-bit PNG, metres x 256 (ORFD dense_depth)
};
const char* to_string(DepthFormat f) noexcept;
// "kitti" / "orfd"; InvalidArgument otherwise.
DepthFormat parse_depth_format(const std::string& s);

struct FrameFiles {
  std::string id;                   // for messages and output names; default: the image's stem
  std::filesystem::path rgb;        // required
  std::filesystem::path lidar;      // KITTI velodyne .bin (needs calib: P2, R0_rect, Tr_velo_to_cam)
  std::filesystem::path depth;      // 16-bit depth PNG
  DepthFormat depth_format = DepthFormat::KittiU16;
  std::filesystem::path calib;      // KITTI (P2 ...) or ORFD (cam_K ...) calib; sniffed by its keys
  bool empty_geometry = false;      // no LiDAR / depth: run with empty geometry (Frame::empty_geometry)
};

struct LoadedFrame {
  std::string id;
  cv::Mat bgr;
  std::vector<pipeline::LidarPoint> points;
  std::optional<pipeline::KittiCalib> kitti_calib;
  std::optional<pipeline::OrfdCalib> orfd_calib;
  cv::Mat depth_mm;     // CV_32F millimetres
  bool lidar = false;   // points + kitti_calib were loaded
  bool empty_geometry = false;

  // A view of this frame (intrinsics from the calib when there is one).
  Frame frame() const;
};

LoadedFrame load_frame(const FrameFiles& files);

// What `vilrt segment` writes into `dir` (created): mask.png, prob.png (round(255 p), the KITTI
// devkit format), heatmap.png, overlay.png (mask tinted over the image with the path drawn),
// path.json, and adi.png (ADI as 8-bit grey) or depth3.png (the three depth3 channels as BGR,
// (x + 1) / 2). Returns the files written.
std::vector<std::filesystem::path> write_segment_outputs(const std::filesystem::path& dir, const LoadedFrame& frame,
                                                         const Result& result, const Pipeline& pipeline);

// `--dump-inputs DIR` (created): raw little-endian float32 files — adi.f32 (H x W camera
// resolution, [0, 1], before any resize) or depth3.f32 (3 x H x W camera resolution, [-1, 1],
// planar), and the network inputs exactly as the model saw them: rgb.f32, geo.f32 (1 x 3 x h x w).
std::vector<std::filesystem::path> dump_inputs(const std::filesystem::path& dir, const LoadedFrame& frame,
                                               const Result& result, const Pipeline& pipeline);

// Raw little-endian float32 writer (Io naming the file on failure).
void write_raw_f32(const std::filesystem::path& file, const float* data, size_t count);

}  // namespace vilrt
