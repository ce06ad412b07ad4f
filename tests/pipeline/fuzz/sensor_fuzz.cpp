// The sensor-reader fuzz entry point (sensor_fuzz.h).
#include "sensor_fuzz.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <span>
#include <string_view>

#include "vilrt/api/eval.h"
#include "vilrt/api/frame_io.h"
#include "vilrt/error.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/ground_truth.h"
#include "vilrt/pipeline/lidar.h"

namespace vilrt::fuzz {

namespace fs = std::filesystem;

const char* to_string(SensorReader r) {
  switch (r) {
    case SensorReader::Velodyne: return "velodyne";
    case SensorReader::KittiCalib: return "kitti-calib";
    case SensorReader::OrfdCalib: return "orfd-calib";
    case SensorReader::KittiDepthPng: return "kitti-depth-png";
    case SensorReader::OrfdDepthPng: return "orfd-depth-png";
    case SensorReader::EvalDatasetList: return "eval-dataset";
    case SensorReader::kCount: break;
  }
  return "?";
}

namespace {

fs::path scratch_dir() {
  static const fs::path d = fs::temp_directory_path() / ("vilrt-sensor-fuzz-" + std::to_string(::getpid()));
  return d;
}

void write_file(const fs::path& p, std::string_view bytes) {
  std::ofstream o(p, std::ios::binary | std::ios::trunc);
  o.write(bytes.data(), std::streamsize(bytes.size()));
}

// The eval layout: the input is lines "relative/path<TAB>contents" (contents with \n escaped as
// \x01); every path that stays inside the scratch dir is created, then the dataset is scanned and
// every sample loaded with its ground truth, as `vilrt eval` does before running the model.
void fuzz_dataset(std::string_view text) {
  if (text.empty()) return;
  const Protocol protocol = (uint8_t(text[0]) & 1) ? Protocol::Orfd : Protocol::Kitti;
  text.remove_prefix(1);
  const fs::path root = scratch_dir() / "dataset";
  std::error_code ec;
  fs::remove_all(root, ec);
  fs::create_directories(root, ec);
  int files = 0;
  while (!text.empty() && files < 16) {
    const size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    const size_t tab = line.find('\t');
    const std::string rel(line.substr(0, tab));
    std::string contents(tab == std::string_view::npos ? std::string_view{} : line.substr(tab + 1));
    for (char& c : contents) c = c == '\x01' ? '\n' : c;
    if (rel.empty() || rel.size() > 64 || rel.front() == '/' || rel.find("..") != std::string::npos ||
        rel.find('\0') != std::string::npos)
      continue;
    const fs::path p = root / rel;
    fs::create_directories(p.parent_path(), ec);
    if (ec) continue;
    if (rel.back() == '/') fs::create_directories(p, ec);
    else write_file(p, contents);
    ++files;
  }
  ScanOptions so;
  so.require_gt = (files & 1) != 0;
  so.allow_missing_geometry = (files & 2) != 0;
  const DatasetScan scan = scan_dataset(root, protocol, so);
  for (const auto& s : scan.samples) {
    try {
      (void)load_frame(s.files);
      if (!s.gt.empty()) (void)(protocol == Protocol::Kitti ? pipeline::read_kitti_road_gt(s.gt) : pipeline::read_orfd_gt(s.gt));
    } catch (const Error&) {
    }
  }
}

}  // namespace

FuzzOutcome fuzz_sensor_input(const uint8_t* data, size_t size) {
  if (size == 0) return FuzzOutcome::Refused;
  const auto reader = SensorReader(data[0] % uint8_t(SensorReader::kCount));
  const std::string_view body(reinterpret_cast<const char*>(data + 1), size - 1);
  std::error_code ec;
  fs::create_directories(scratch_dir(), ec);
  try {
    switch (reader) {
      case SensorReader::Velodyne:
        (void)pipeline::parse_kitti_velodyne(std::as_bytes(std::span(body.data(), body.size())), "fuzz.bin");
        break;
      case SensorReader::KittiCalib: (void)pipeline::parse_kitti_calib(body, "fuzz_calib.txt"); break;
      case SensorReader::OrfdCalib: (void)pipeline::parse_orfd_calib(body, "fuzz_calib.txt"); break;
      case SensorReader::KittiDepthPng:
      case SensorReader::OrfdDepthPng: {
        const fs::path p = scratch_dir() / "depth.png";
        write_file(p, body);
        const cv::Mat m = reader == SensorReader::KittiDepthPng ? pipeline::read_kitti_depth_u16(p) : pipeline::read_orfd_dense_depth(p);
        if (!m.empty()) (void)pipeline::encode_depth3(m, {});
        break;
      }
      case SensorReader::EvalDatasetList: fuzz_dataset(body); break;
      case SensorReader::kCount: break;
    }
  } catch (const Error&) {
    return FuzzOutcome::Refused;
  }
  return FuzzOutcome::Accepted;
}

}  // namespace vilrt::fuzz
