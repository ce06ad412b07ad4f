#include "vilrt/pipeline/calib.h"

#include <cctype>
#include <charconv>
#include <cmath>

#include <Eigen/LU>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

const std::vector<double>& require(const std::map<std::string, std::vector<double>>& kv, const std::string& key,
                                   std::size_t count, std::string_view source) {
  auto it = kv.find(key);
  if (it == kv.end()) fail(ErrorCategory::Io, "calib '{}': missing key '{}'", source, key);
  if (it->second.size() != count)
    fail(ErrorCategory::Io, "calib '{}': key '{}' has {} values, expected {}", source, key, it->second.size(), count);
  return it->second;
}

template <int R, int C>
Eigen::Matrix<double, R, C> row_major(const std::vector<double>& v) {
  Eigen::Matrix<double, R, C> m;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) m(r, c) = v[static_cast<std::size_t>(r) * C + c];
  return m;
}

// A rigid rotation: R^T R = I and det R = +1, to `tol` (calib files print 6-9 digits). A zero,
// scaled or singular matrix would project every point to garbage (or divide by zero) downstream.
void require_rotation(const Eigen::Matrix3d& r, std::string_view source, std::string_view what) {
  const double orth = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = r.determinant();
  constexpr double tol = 1e-2;
  if (!(orth <= tol) || !(std::fabs(det - 1.0) <= tol))
    fail(ErrorCategory::Io,
         "calib '{}': {} is not a rotation (max |R^T R - I| = {:.3g}, det = {:.3g}; expected an orthonormal matrix with "
         "det +1, within {})",
         source, what, orth, det, tol);
}

void require_focal(double fx, double fy, std::string_view source, std::string_view key) {
  if (!(fx > 0 && fy > 0))
    fail(ErrorCategory::Io, "calib '{}': {} focal lengths must be > 0 (fx = {}, fy = {})", source, key, fx, fy);
}

}  // namespace

std::map<std::string, std::vector<double>> parse_calib_text(std::string_view text, std::string_view source) {
  std::map<std::string, std::vector<double>> out;
  int line_no = 0;
  while (!text.empty()) {
    auto nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    ++line_no;
    line = trim(line);
    if (line.empty()) continue;
    auto colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0)
      fail(ErrorCategory::Io, "calib '{}' line {}: expected 'KEY: values', got '{}'", source, line_no, line);
    std::string key(trim(line.substr(0, colon)));
    std::string_view rest = line.substr(colon + 1);
    std::vector<double> values;
    while (true) {
      rest = trim(rest);
      if (rest.empty()) break;
      auto end = rest.find_first_of(" \t\r");
      std::string_view tok = rest.substr(0, end);
      double v = 0;
      auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (ec != std::errc() || ptr != tok.data() + tok.size() || !std::isfinite(v))
        fail(ErrorCategory::Io, "calib '{}' line {}: key '{}' has a non-numeric value '{}'", source, line_no, key, tok);
      values.push_back(v);
      rest = end == std::string_view::npos ? std::string_view{} : rest.substr(end);
    }
    if (!out.emplace(key, std::move(values)).second)
      fail(ErrorCategory::Io, "calib '{}' line {}: key '{}' appears twice", source, line_no, key);
  }
  return out;
}

std::map<std::string, std::vector<double>> read_calib_file(const std::filesystem::path& path) {
  return parse_calib_text(detail::read_text_file(path, "calib"), path.string());
}

Eigen::Matrix<double, 3, 4> KittiCalib::velo_to_image() const {
  Eigen::Matrix4d r0 = Eigen::Matrix4d::Identity();
  r0.topLeftCorner<3, 3>() = R0_rect;
  Eigen::Matrix4d tr = Eigen::Matrix4d::Identity();
  tr.topRows<3>() = Tr_velo_to_cam;
  return P2 * r0 * tr;
}

KittiCalib parse_kitti_calib(std::string_view text, std::string_view source) {
  auto kv = parse_calib_text(text, source);
  KittiCalib c;
  c.P2 = row_major<3, 4>(require(kv, "P2", 12, source));
  c.R0_rect = row_major<3, 3>(require(kv, "R0_rect", 9, source));
  c.Tr_velo_to_cam = row_major<3, 4>(require(kv, "Tr_velo_to_cam", 12, source));
  require_focal(c.P2(0, 0), c.P2(1, 1), source, "P2");
  require_rotation(c.R0_rect, source, "R0_rect");
  require_rotation(c.Tr_velo_to_cam.leftCols<3>(), source, "the rotation of Tr_velo_to_cam");
  return c;
}

KittiCalib read_kitti_calib(const std::filesystem::path& path) {
  return parse_kitti_calib(detail::read_text_file(path, "calib"), path.string());
}

OrfdCalib parse_orfd_calib(std::string_view text, std::string_view source) {
  auto kv = parse_calib_text(text, source);
  OrfdCalib c;
  c.cam_K = row_major<3, 3>(require(kv, "cam_K", 9, source));
  c.cam_RT = row_major<4, 4>(require(kv, "cam_RT", 16, source));
  c.lidar_R = row_major<3, 3>(require(kv, "lidar_R", 9, source));
  c.lidar_T = row_major<3, 1>(require(kv, "lidar_T", 3, source));
  require_focal(c.cam_K(0, 0), c.cam_K(1, 1), source, "cam_K");
  require_rotation(c.cam_RT.topLeftCorner<3, 3>(), source, "the rotation of cam_RT");
  require_rotation(c.lidar_R, source, "lidar_R");
  return c;
}

OrfdCalib read_orfd_calib(const std::filesystem::path& path) {
  return parse_orfd_calib(detail::read_text_file(path, "calib"), path.string());
}

}  // namespace vilrt::pipeline
