#include "vilrt/pipeline/path.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

struct Run {
  int left, right;
};

void runs_of_row(const std::uint8_t* r, int W, int min_w, std::vector<Run>& out) {
  out.clear();
  int x = 0;
  while (x < W) {
    while (x < W && !r[x]) ++x;
    if (x >= W) break;
    int l = x;
    while (x < W && r[x]) ++x;
    if (x - l >= min_w) out.push_back({l, x - 1});
  }
}

}  // namespace

CenterPath extract_center_path(const cv::Mat& mask, const PathOptions& o) {
  if (mask.empty() || mask.type() != CV_8U) fail(ErrorCategory::InvalidArgument, "centre path: expected a CV_8U mask");
  if (o.min_run_px < 1 || o.smooth_window < 1 || o.smooth_window % 2 == 0)
    fail(ErrorCategory::InvalidArgument, "centre path: min_run_px {} must be >= 1 and smooth_window {} odd and >= 1",
         o.min_run_px, o.smooth_window);
  const int H = mask.rows, W = mask.cols;
  const double start_col = o.start_column < 0 ? (W - 1) / 2.0 : o.start_column;
  const int max_start = o.max_start_rows < 0 ? (H + 1) / 2 : o.max_start_rows;
  CenterPath path;
  std::vector<Run> runs;
  Run prev{0, -1};
  bool started = false;
  for (int y = H - 1; y >= 0; --y) {
    runs_of_row(mask.ptr<std::uint8_t>(y), W, o.min_run_px, runs);
    if (!started) {
      if (H - 1 - y >= max_start) break;
      if (runs.empty()) continue;
      // The run containing the start column, else the nearest one (ties: leftmost).
      double best_d = 1e300;
      for (const Run& r : runs) {
        const double d = start_col < r.left ? r.left - start_col : (start_col > r.right ? start_col - r.right : 0.0);
        if (d < best_d) {
          best_d = d;
          prev = r;
        }
      }
      started = true;
    } else {
      int best_ov = 0;
      Run best{0, -1};
      for (const Run& r : runs) {
        const int ov = std::min(r.right, prev.right) - std::max(r.left, prev.left) + 1;
        if (ov > best_ov) {
          best_ov = ov;
          best = r;
        }
      }
      if (best_ov <= 0) break;
      prev = best;
    }
    PathPoint p;
    p.row = y;
    p.left = prev.left;
    p.right = prev.right;
    p.raw_u = (prev.left + prev.right) / 2.0;
    path.points.push_back(p);
  }
  // Smoother: running median (rejects single-row glitches such as a half-labelled row), then a
  // running mean (removes jitter), both over smooth_window rows centred on the point and cut at
  // the ends of the path (the window keeps only the rows that exist).
  const int n = static_cast<int>(path.points.size());
  const int half = o.smooth_window / 2;
  std::vector<double> med(n), buf;
  for (int i = 0; i < n; ++i) {
    buf.clear();
    for (int j = std::max(0, i - half); j <= std::min(n - 1, i + half); ++j) buf.push_back(path.points[j].raw_u);
    std::sort(buf.begin(), buf.end());
    const std::size_t m = buf.size();
    med[i] = m % 2 ? buf[m / 2] : (buf[m / 2 - 1] + buf[m / 2]) / 2.0;
  }
  for (int i = 0; i < n; ++i) {
    double s = 0;
    int c = 0;
    for (int j = std::max(0, i - half); j <= std::min(n - 1, i + half); ++j, ++c) s += med[j];
    path.points[i].u = s / c;
  }
  return path;
}

std::optional<GroundPoint> pixel_to_ground(double u, double v, const CameraIntrinsics& k, const PurePursuitOptions& o) {
  if (!(k.fx > 0 && k.fy > 0))
    fail(ErrorCategory::InvalidArgument,
         "pixel_to_ground: camera intrinsics focal lengths must be > 0 (fx = {}, fy = {}; from the frame's calib)", k.fx, k.fy);
  if (!(o.camera_height_m > 0)) fail(ErrorCategory::InvalidArgument, "pixel_to_ground: camera_height_m must be > 0");
  // Ray in the camera frame (x right, y down, z forward), rotated into a level frame by the pitch.
  const double rx = (u - k.cx) / k.fx, ry = (v - k.cy) / k.fy, rz = 1.0;
  const double c = std::cos(o.camera_pitch_rad), s = std::sin(o.camera_pitch_rad);
  const double ly = c * ry + s * rz;   // downward component
  const double lz = -s * ry + c * rz;  // forward component
  if (!(ly > 1e-9)) return std::nullopt;
  const double t = o.camera_height_m / ly;
  return GroundPoint{t * lz, -t * rx};
}

DriveCommand pure_pursuit(const CenterPath& path, const CameraIntrinsics& k, const PurePursuitOptions& o) {
  if (!(o.lookahead_m > 0) || !(o.speed_mps >= 0) || !std::isfinite(o.speed_mps) || !(o.max_omega_rad_s > 0) ||
      !std::isfinite(o.lookahead_m) || !std::isfinite(o.max_omega_rad_s))
    fail(ErrorCategory::InvalidArgument,
         "pure pursuit: lookahead_m ({}) and max_omega_rad_s ({}) must be finite and > 0, speed_mps ({}) finite and >= 0",
         o.lookahead_m, o.max_omega_rad_s, o.speed_mps);
  DriveCommand cmd;
  bool any = false;
  for (const PathPoint& p : path.points) {
    auto g = pixel_to_ground(p.u, p.row, k, o);
    if (!g || g->forward_m <= 0) break;  // at/above the horizon: farther rows cannot be projected
    any = true;
    cmd.target = *g;
    cmd.target_u = p.u;
    cmd.target_v = p.row;
    if (std::hypot(g->forward_m, g->left_m) >= o.lookahead_m) {
      cmd.reached_lookahead = true;
      break;
    }
  }
  if (!any) return DriveCommand{};
  const double d2 = cmd.target.forward_m * cmd.target.forward_m + cmd.target.left_m * cmd.target.left_m;
  cmd.valid = true;
  cmd.curvature = 2.0 * cmd.target.left_m / d2;
  cmd.v = o.speed_mps;
  if (std::fabs(cmd.v * cmd.curvature) > o.max_omega_rad_s) cmd.v = o.max_omega_rad_s / std::fabs(cmd.curvature);
  cmd.omega = cmd.v * cmd.curvature;
  return cmd;
}

nlohmann::json path_to_json(const CenterPath& path, const DriveCommand& cmd, const PathOptions& po,
                            const PurePursuitOptions& pp) {
  nlohmann::json j;
  nlohmann::json pts = nlohmann::json::array();
  for (const PathPoint& p : path.points)
    pts.push_back({{"row", p.row}, {"left", p.left}, {"right", p.right}, {"raw_u", p.raw_u}, {"u", p.u}});
  j["points"] = std::move(pts);
  j["command"] = {{"valid", cmd.valid},
                  {"v_mps", cmd.v},
                  {"omega_rad_s", cmd.omega},
                  {"curvature_per_m", cmd.curvature},
                  {"reached_lookahead", cmd.reached_lookahead},
                  {"target", {{"u", cmd.target_u}, {"v", cmd.target_v}, {"forward_m", cmd.target.forward_m},
                              {"left_m", cmd.target.left_m}}}};
  j["path_options"] = {{"min_run_px", po.min_run_px}, {"smooth_window", po.smooth_window},
                       {"start_column", po.start_column}, {"max_start_rows", po.max_start_rows}};
  j["pursuit_options"] = {{"camera_height_m", pp.camera_height_m}, {"camera_pitch_rad", pp.camera_pitch_rad},
                          {"lookahead_m", pp.lookahead_m}, {"speed_mps", pp.speed_mps},
                          {"max_omega_rad_s", pp.max_omega_rad_s}};
  return j;
}

void write_path_json(const std::filesystem::path& file, const CenterPath& path, const DriveCommand& cmd,
                     const PathOptions& po, const PurePursuitOptions& pp) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(ErrorCategory::Io, "path json '{}': cannot open for writing", file.string());
  out << path_to_json(path, cmd, po, pp).dump(2) << '\n';
  out.flush();
  if (!out) fail(ErrorCategory::Io, "path json '{}': write failed", file.string());
}

cv::Mat draw_path(const cv::Mat& bgr, const CenterPath& path, const DriveCommand& cmd) {
  if (bgr.empty() || bgr.type() != CV_8UC3) fail(ErrorCategory::InvalidArgument, "draw_path: expected an 8-bit BGR image");
  cv::Mat out = bgr.clone();
  for (std::size_t i = 1; i < path.points.size(); ++i) {
    const auto& a = path.points[i - 1];
    const auto& b = path.points[i];
    cv::line(out, {static_cast<int>(std::lround(a.u)), a.row}, {static_cast<int>(std::lround(b.u)), b.row},
             cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  }
  if (cmd.valid)
    cv::circle(out, {static_cast<int>(std::lround(cmd.target_u)), static_cast<int>(std::lround(cmd.target_v))}, 6,
               cv::Scalar(255, 255, 0), 2, cv::LINE_AA);
  return out;
}

}  // namespace vilrt::pipeline
