// robot_app — a robot's perception loop on the vilrt embedding API.
//
//   robot_app --plan FILE.plan --sequence DIR --layout kitti|orfd [--out DIR] [--threads N]
//             [--backend auto|cpu|vulkan] [--speed M/S] [--camera-height M]
//
// DIR is a sequence of frames in the KITTI layout (image_2/, velodyne/ + calib/ -> LiDAR ADI, or
// depth_u16/) or the ORFD layout (image_data/, dense_depth/, calib/). One Pipeline (one execution
// context, one reused ADI computer) processes every frame in order, as a robot's camera/LiDAR
// callback would; each frame prints its drive command and latency, the end a latency summary.
// With --out, each frame's overlay (mask + path) and path JSON are written there.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "vilrt/vilrt.h"

namespace {

struct Args {
  std::string plan, sequence, layout = "kitti", out, backend = "auto";
  int threads = 0;
  double speed = 1.0, camera_height = -1;
};

[[noreturn]] void usage(const char* msg) {
  std::fprintf(stderr,
               "robot_app: %s\nusage: robot_app --plan FILE.plan --sequence DIR --layout kitti|orfd [--out DIR]\n"
               "                 [--threads N] [--backend auto|cpu|vulkan] [--speed M/S] [--camera-height M]\n",
               msg);
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + k).c_str());
      return argv[++i];
    };
    if (k == "--plan") a.plan = val();
    else if (k == "--sequence") a.sequence = val();
    else if (k == "--layout") a.layout = val();
    else if (k == "--out") a.out = val();
    else if (k == "--backend") a.backend = val();
    else if (k == "--threads") a.threads = std::stoi(val());
    else if (k == "--speed") a.speed = std::stod(val());
    else if (k == "--camera-height") a.camera_height = std::stod(val());
    else usage(("unknown option " + k).c_str());
  }
  if (a.plan.empty() || a.sequence.empty()) usage("--plan and --sequence are required");
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  try {
    // Frames of the sequence (no ground truth needed), in file order.
    vilrt::ScanOptions scan;
    scan.require_gt = false;
    const vilrt::DatasetScan seq = vilrt::scan_dataset(a.sequence, vilrt::parse_protocol(a.layout), scan);
    for (const auto& n : seq.notes) fmt::print("note: {}\n", n);

    // One engine, one pipeline for the stream.
    vilrt::rt::EngineOptions eo;
    eo.backend = a.backend;
    eo.threads = a.threads;
    vilrt::PipelineOptions po;
    po.pursuit.speed_mps = a.speed;
    if (a.camera_height > 0) po.pursuit.camera_height_m = a.camera_height;
    vilrt::Pipeline pipe = vilrt::Pipeline::open(a.plan, po, eo);
    fmt::print("vilrt {} | {} frames from {}\n{}", vilrt::version(), seq.samples.size(), a.sequence, pipe.describe());

    vilrt::Result r;  // reused: process() writes into its buffers
    std::vector<vilrt::Latency> lat;
    for (const auto& s : seq.samples) {
      const vilrt::LoadedFrame lf = vilrt::load_frame(s.files);  // the sensor driver's job on a robot
      pipe.process(lf.frame(), r);
      lat.push_back(r.latency);
      const double road = 100.0 * cv::countNonZero(r.mask) / double(r.mask.total());
      const auto& c = r.command;
      fmt::print("{:<16} {:>6} road {:5.1f} %  path {:3d} rows  cmd {}  | {}\n", lf.id, vilrt::to_string(r.geometry), road,
                 int(r.path.points.size()),
                 c.valid ? fmt::format("v {:.2f} m/s omega {:+.3f} rad/s (target {:.1f} m ahead, {:+.1f} m left)", c.v,
                                       c.omega, c.target.forward_m, c.target.left_m)
                         : std::string("none (no path or no intrinsics)"),
                 vilrt::format_latency(r.latency));
      if (!a.out.empty()) {
        const std::filesystem::path dir = std::filesystem::path(a.out) / lf.id;
        vilrt::write_segment_outputs(dir, lf, r, pipe);
      }
    }
    // The first frame pays one-time costs (first touch of buffers); summarise the rest when there are.
    std::span<const vilrt::Latency> steady(lat);
    if (steady.size() > 2) steady = steady.subspan(1);
    fmt::print("latency over {} frame(s){}:\n{}", steady.size(), steady.size() < lat.size() ? " (first left out)" : "",
               vilrt::format_latency_summary(vilrt::summarize(steady)));
  } catch (const vilrt::Error& e) {
    std::fprintf(stderr, "robot_app: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
