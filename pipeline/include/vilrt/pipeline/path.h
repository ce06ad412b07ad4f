// vilrt/pipeline/path.h — centre path of the drivable area and a pure-pursuit (v, omega) command.
//
// Path: rows are scanned from the bottom of the mask up. In the start row the drivable run
// (maximal horizontal segment of road pixels, at least min_run_px wide) containing the start
// column, else the one nearest to it, is taken; every following row takes the run that overlaps
// the previous row's run the most (ties: the earlier, i.e. leftmost, run); the path ends at the
// first row without an overlapping run. Centre = (left + right) / 2; the centres are smoothed by
// a running median and then a running mean, both over smooth_window rows centred on the point
// (cut at the path's ends).
// Pure pursuit: path pixels are projected onto a flat ground plane (pinhole intrinsics, camera
// height, pitch); the target is the first path point at least lookahead_m away (else the farthest
// projectable one); curvature = 2 * lateral / distance^2, omega = v * curvature.
// Ownership: value types. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error (InvalidArgument) for bad options / mask type, Io for JSON output.
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "vilrt/pipeline/calib.h"

namespace vilrt::pipeline {

struct PathOptions {
  int min_run_px = 5;          // runs narrower than this are ignored (mask noise)
  int smooth_window = 15;      // rows of the running median and mean (odd; 1 = no smoothing)
  double start_column = -1;    // column the path starts from; < 0 = image centre (width - 1) / 2
  int max_start_rows = -1;     // rows searched upwards for the start run; < 0 = half the height
};

struct PathPoint {
  int row = 0;        // image row v
  int left = 0;       // run [left, right], inclusive
  int right = 0;
  double raw_u = 0;   // (left + right) / 2
  double u = 0;       // smoothed centre column
};

struct CenterPath {
  std::vector<PathPoint> points;  // bottom-up, one per row, consecutive rows
  bool empty() const { return points.empty(); }
};

// mask: CV_8U, non-zero = drivable, at camera resolution.
CenterPath extract_center_path(const cv::Mat& mask, const PathOptions& options = {});

struct PurePursuitOptions {
  double camera_height_m = 1.65;   // camera above the ground plane (KITTI: 1.65 m)
  double camera_pitch_rad = 0.0;   // downward tilt of the optical axis
  double lookahead_m = 8.0;        // ground distance to the target point
  double speed_mps = 1.0;          // commanded forward speed
  double max_omega_rad_s = 1.0;    // |omega| limit; above it v is reduced, keeping the curvature
};

// Flat-ground point in the robot frame: origin below the camera, forward and left (metres).
struct GroundPoint {
  double forward_m = 0;
  double left_m = 0;
};
// Ray through pixel (u, v) intersected with the ground; nullopt at/above the horizon.
std::optional<GroundPoint> pixel_to_ground(double u, double v, const CameraIntrinsics& k,
                                           const PurePursuitOptions& options = {});

struct DriveCommand {
  bool valid = false;              // false: no path / nothing projectable (v = omega = 0)
  double v = 0;                    // m/s
  double omega = 0;                // rad/s, positive = turn left (counter-clockwise seen from above)
  double curvature = 0;            // 1/m, positive = left
  bool reached_lookahead = false;  // false: target is the farthest point, nearer than lookahead_m
  GroundPoint target;
  double target_u = 0, target_v = 0;
};
DriveCommand pure_pursuit(const CenterPath& path, const CameraIntrinsics& k,
                          const PurePursuitOptions& options = {});

nlohmann::json path_to_json(const CenterPath& path, const DriveCommand& command, const PathOptions& path_options,
                            const PurePursuitOptions& pursuit_options);
void write_path_json(const std::filesystem::path& file, const CenterPath& path, const DriveCommand& command,
                     const PathOptions& path_options = {}, const PurePursuitOptions& pursuit_options = {});
// Draws the path (smoothed centres) and the target on a BGR image copy.
cv::Mat draw_path(const cv::Mat& bgr, const CenterPath& path, const DriveCommand& command);

}  // namespace vilrt::pipeline
