#include "vilrt/pipeline/lidar.h"

#include <bit>
#include <cmath>
#include <cstring>

#include "internal.h"

namespace vilrt::pipeline {

static_assert(std::endian::native == std::endian::little, "KITTI .bin reader assumes a little-endian host");

std::vector<LidarPoint> parse_kitti_velodyne(std::span<const std::byte> bytes, std::string_view source) {
  constexpr std::size_t kStride = 4 * sizeof(float);
  if (bytes.size() % kStride != 0)
    fail(ErrorCategory::Io, "velodyne '{}': size {} bytes is not a multiple of 16 (x, y, z, reflectance float32)",
         source, bytes.size());
  std::vector<LidarPoint> pts(bytes.size() / kStride);
  if (!pts.empty()) std::memcpy(pts.data(), bytes.data(), bytes.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto& p = pts[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.reflectance))
      fail(ErrorCategory::Io, "velodyne '{}': point {} has a non-finite value ({}, {}, {}, {})", source, i, p.x, p.y,
           p.z, p.reflectance);
  }
  return pts;
}

std::vector<LidarPoint> read_kitti_velodyne(const std::filesystem::path& path) {
  std::string data = detail::read_text_file(path, "velodyne");
  return parse_kitti_velodyne(std::as_bytes(std::span(data.data(), data.size())), path.string());
}

}  // namespace vilrt::pipeline
