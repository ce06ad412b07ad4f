// vilrt/pipeline/lidar.h — KITTI Velodyne scans (.bin: little-endian float32 x, y, z, reflectance).
//
// Ownership: returns a vector the caller owns. Thread-safety: free functions, no shared state.
// Failure modes: vilrt::Error (Io) naming the file: missing/unreadable, size not a multiple of
// 16 bytes, or a non-finite (NaN/Inf) coordinate (the message gives the point index). Non-finite
// points are an error rather than silently dropped, so corrupt scans are noticed.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

namespace vilrt::pipeline {

struct LidarPoint {
  float x = 0, y = 0, z = 0, reflectance = 0;  // Velodyne frame: x forward, y left, z up (metres)
};

std::vector<LidarPoint> read_kitti_velodyne(const std::filesystem::path& path);
// Same checks on an in-memory copy of a .bin file; `source` names it in errors.
std::vector<LidarPoint> parse_kitti_velodyne(std::span<const std::byte> bytes, std::string_view source);

}  // namespace vilrt::pipeline
