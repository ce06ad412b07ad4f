// vilrt segment --plan FILE --rgb IMG (--lidar BIN --calib TXT | --depth PNG [--depth-format kitti|orfd]
//               [--calib TXT]) -o DIR [--dump-inputs DIR] [--repeat N] — one frame through the Pipeline:
// writes mask, probability, heatmap, overlay (+ path), ADI / depth3 visualisation and path JSON, and
// prints the drive command and the latency breakdown.
#include <fmt/core.h>

#include <cmath>
#include <utility>

#include "commands.h"
#include "vilrt/error.h"
#include "vilrt/vilrt.h"

namespace vilrt::cli {

namespace {
struct SegmentArgs {
  std::string plan, rgb, lidar, calib, depth, depth_format = "kitti", out, dump, backend = "auto";
  int threads = 0, adi_threads = 2, repeat = 1, warmup = 1;
  float threshold = 0.5f;
  double camera_height = 1.65, lookahead = 8.0, speed = 1.0;
};

// Commanded speeds above this are refused: LiteViLNet's robots are slow ground vehicles, and a
// typo (or "inf") must not become a command.
constexpr double kMaxSpeedMps = 20.0;

void segment(const SegmentArgs& a) {
  if (!std::isfinite(a.speed) || a.speed < 0 || a.speed > kMaxSpeedMps)
    fail(ErrorCategory::InvalidArgument, "segment: --speed {} m/s is out of range (expected a finite value in [0, {}])",
         a.speed, kMaxSpeedMps);
  for (const auto& [name, v] : {std::pair{"--camera-height", a.camera_height}, std::pair{"--lookahead", a.lookahead}})
    if (!std::isfinite(v) || !(v > 0))
      fail(ErrorCategory::InvalidArgument, "segment: {} {} is out of range (expected a finite value > 0, in m)", name, v);
  if (a.lidar.empty() == a.depth.empty())
    fail(ErrorCategory::InvalidArgument, "segment: give the geometry as either --lidar BIN --calib TXT or --depth PNG");
  if (!a.lidar.empty() && a.calib.empty())
    fail(ErrorCategory::InvalidArgument, "segment: --lidar '{}' needs --calib (KITTI calib with P2, R0_rect, Tr_velo_to_cam)",
         a.lidar);
  FrameFiles files;
  files.rgb = a.rgb;
  files.lidar = a.lidar;
  files.calib = a.calib;
  files.depth = a.depth;
  files.depth_format = parse_depth_format(a.depth_format);
  const LoadedFrame frame = load_frame(files);

  rt::EngineOptions eo;
  eo.backend = a.backend;
  eo.threads = a.threads;
  eo.log_config = false;  // describe() below prints the configuration
  PipelineOptions po;
  po.threshold = a.threshold;
  po.adi.num_threads = a.adi_threads;
  po.pursuit.camera_height_m = a.camera_height;
  po.pursuit.lookahead_m = a.lookahead;
  po.pursuit.speed_mps = a.speed;
  Pipeline pipe = Pipeline::open(a.plan, po, eo);
  fmt::print("{}", pipe.describe());
  const auto& meta = pipe.engine().plan().metadata;
  if (auto it = meta.find("seed"); it != meta.end())
    fmt::print("note      the plan records weight seed {}: unless its weights came from a trained dump, the mask is "
               "not a trained prediction\n", it->second);

  const Frame f = frame.frame();
  fmt::print("frame     {} {}x{}, {}\n", frame.id, frame.bgr.cols, frame.bgr.rows,
             frame.lidar ? fmt::format("LiDAR {} points", frame.points.size())
                         : fmt::format("depth ({})", to_string(files.depth_format)));
  Result r;
  std::vector<Latency> timed;
  if (a.repeat > 1) timed = time_end_to_end(pipe, f, a.warmup, a.repeat);
  pipe.process(f, r);  // the run whose outputs are written
  const auto written = write_segment_outputs(a.out, frame, r, pipe);
  if (!a.dump.empty()) {
    const auto dumped = dump_inputs(a.dump, frame, r, pipe);
    for (const auto& p : dumped) fmt::print("dumped    {}\n", p.string());
  }
  for (const auto& p : written) fmt::print("wrote     {}\n", p.string());
  if (r.nonfinite_logits > 0)
    fmt::print(stderr, "WARNING   {} of {} logits are NaN or Inf (frame {}: a sensor value or a weight is NaN/Inf); those "
               "pixels are marked not drivable\n", r.nonfinite_logits, r.prob_input.total(), frame.id);
  const double road = 100.0 * cv::countNonZero(r.mask) / double(r.mask.total());
  fmt::print("mask      {} geometry, road {:.1f} % of {}x{} pixels, path {} rows\n", to_string(r.geometry), road,
             r.camera_size.width, r.camera_size.height, r.path.points.size());
  if (r.command.valid)
    fmt::print("command   v {:.2f} m/s, omega {:+.3f} rad/s, curvature {:+.4f} 1/m, target {:.1f} m ahead {:+.1f} m left{}\n",
               r.command.v, r.command.omega, r.command.curvature, r.command.target.forward_m, r.command.target.left_m,
               r.command.reached_lookahead ? "" : " (short of the look-ahead)");
  else
    fmt::print("command   none ({})\n", r.path.empty() ? "no drivable path" : "no camera intrinsics (give --calib)");
  fmt::print("latency   {}\n", format_latency(r.latency));
  if (!timed.empty())
    fmt::print("end to end, {} warm-up + {} timed runs on this frame:\n{}", a.warmup, a.repeat,
               format_latency_summary(summarize(timed)));
}
}  // namespace

void add_segment(CLI::App& app) {
  auto a = std::make_shared<SegmentArgs>();
  auto* c = app.add_subcommand("segment", "Segment one frame (RGB + LiDAR or depth) with a plan: mask, path, latency");
  c->add_option("--plan", a->plan, "compiled plan (vilrt compile)")->required();
  c->add_option("--rgb", a->rgb, "camera image (PNG/JPEG, 8-bit colour)")->required();
  c->add_option("--lidar", a->lidar, "KITTI velodyne scan .bin (float32 x y z r) -> ADI");
  c->add_option("--calib", a->calib, "calib file: KITTI (P2, R0_rect, Tr_velo_to_cam) or ORFD (cam_K, ...)");
  c->add_option("--depth", a->depth, "16-bit depth PNG -> depth3");
  c->add_option("--depth-format", a->depth_format, "depth PNG units: kitti (mm) or orfd (m x 256)")
      ->check(CLI::IsMember({"kitti", "orfd"}))
      ->default_val("kitti");
  c->add_option("-o,--output", a->out, "output directory")->required();
  c->add_option("--dump-inputs", a->dump, "also write adi.f32 / depth3.f32 (camera resolution) and rgb.f32, geo.f32 "
                                          "(network inputs) as raw float32");
  c->add_option("--backend", a->backend, "auto (the plan's), cpu or vulkan")
      ->check(CLI::IsMember({"auto", "cpu", "vulkan"}))
      ->default_val("auto");
  c->add_option("--threads", a->threads, "CPU worker threads of the model (0 = one per core)")->default_val(0);
  c->add_option("--adi-threads", a->adi_threads, "worker threads of the ADI computation")->default_val(2);
  c->add_option("--threshold", a->threshold, "road where p > threshold")->default_val(0.5f);
  c->add_option("--camera-height", a->camera_height, "camera height above the ground (m), pure pursuit")->default_val(1.65);
  c->add_option("--lookahead", a->lookahead, "pure-pursuit look-ahead distance (m)")->default_val(8.0);
  c->add_option("--speed", a->speed, "commanded speed (m/s, finite, 0 to 20)")->default_val(1.0);
  c->add_option("--repeat", a->repeat, "time N end-to-end runs of the frame (after --warmup) and print the summary")
      ->default_val(1)
      ->check(CLI::PositiveNumber);
  c->add_option("--warmup", a->warmup, "untimed runs before --repeat")->default_val(1)->check(CLI::NonNegativeNumber);
  c->callback([a] { segment(*a); });
}

}  // namespace vilrt::cli
