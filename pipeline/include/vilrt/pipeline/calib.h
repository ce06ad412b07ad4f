// vilrt/pipeline/calib.h — calibration files: KITTI (P2, R0_rect, Tr_velo_to_cam) and ORFD.
//
// Ownership: returns values. Thread-safety: free functions without shared state.
// Failure modes: vilrt::Error (Io) naming the file and the problem: file missing/unreadable, a
// required key missing, a non-numeric value, or a wrong number of values for a key; a focal length
// <= 0 (P2 / cam_K) or a rotation (R0_rect, Tr_velo_to_cam's, cam_RT's, lidar_R) that is not
// orthonormal with det +1 (zero, scaled or singular matrices), with the values found.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace vilrt::pipeline {

// Every "key: v0 v1 ..." line of a calibration file. Blank lines are skipped; a line without ':'
// or a value that is not a number is an error naming `source` and the line.
std::map<std::string, std::vector<double>> parse_calib_text(std::string_view text, std::string_view source);
std::map<std::string, std::vector<double>> read_calib_file(const std::filesystem::path& path);

struct KittiCalib {
  Eigen::Matrix<double, 3, 4> P2;
  Eigen::Matrix3d R0_rect;
  Eigen::Matrix<double, 3, 4> Tr_velo_to_cam;

  // P2 * [R0_rect 0; 0 1] * [Tr_velo_to_cam; 0 0 0 1]: Velodyne point (homogeneous) -> image_2.
  Eigen::Matrix<double, 3, 4> velo_to_image() const;
};

// KITTI road / object calib (keys P2, R0_rect, Tr_velo_to_cam required; others ignored).
KittiCalib read_kitti_calib(const std::filesystem::path& path);
KittiCalib parse_kitti_calib(std::string_view text, std::string_view source);

// ORFD calib: cam_K (3x3), cam_RT (4x4), lidar_R (3x3), lidar_T (3), all row-major.
struct OrfdCalib {
  Eigen::Matrix3d cam_K;
  Eigen::Matrix4d cam_RT;
  Eigen::Matrix3d lidar_R;
  Eigen::Vector3d lidar_T;
};
OrfdCalib read_orfd_calib(const std::filesystem::path& path);
OrfdCalib parse_orfd_calib(std::string_view text, std::string_view source);

// Pinhole intrinsics of the camera whose pixels the masks/paths are in.
struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  static CameraIntrinsics from_kitti(const KittiCalib& c) {
    return {c.P2(0, 0), c.P2(1, 1), c.P2(0, 2), c.P2(1, 2)};
  }
  static CameraIntrinsics from_orfd(const OrfdCalib& c) {
    return {c.cam_K(0, 0), c.cam_K(1, 1), c.cam_K(0, 2), c.cam_K(1, 2)};
  }
  // Intrinsics of the same camera after resizing the image by (sx, sy) (pixel-centre convention).
  CameraIntrinsics scaled(double sx, double sy) const {
    return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5};
  }
};

}  // namespace vilrt::pipeline
