// sensor_fuzz.h — one entry point for fuzzing the sensor readers: the first byte picks the reader,
// the rest is the file's contents. Returns normally when the reader accepted the input or refused
// it with a vilrt::Error; any other exception escapes (a bug, as is a crash or a sanitizer report).
// Thread-safety: uses one scratch file per process (not re-entrant).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace vilrt::fuzz {

enum class SensorReader : uint8_t {
  Velodyne,        // KITTI velodyne .bin (float32 x y z r)
  KittiCalib,      // P2, R0_rect, Tr_velo_to_cam
  OrfdCalib,       // cam_K, cam_RT, lidar_R, lidar_T
  KittiDepthPng,   // 16-bit depth PNG, millimetres
  OrfdDepthPng,    // 16-bit depth PNG, metres x 256
  EvalDatasetList, // vilrt eval's dataset layout: the input is a file list, laid out under a scratch dir
  kCount
};
const char* to_string(SensorReader r);

// Outcome, for the corpus replay's counts.
enum class FuzzOutcome { Accepted, Refused };
FuzzOutcome fuzz_sensor_input(const uint8_t* data, size_t size);

}  // namespace vilrt::fuzz
