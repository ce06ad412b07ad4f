// Frames from files; the files `vilrt segment` writes.
#include "vilrt/api/frame_io.h"

#include <fstream>

#include <opencv2/imgproc.hpp>

#include "vilrt/error.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/postprocess.h"

namespace vilrt {

const char* to_string(DepthFormat f) noexcept {
  switch (f) {
    case DepthFormat::KittiU16: return "kitti";
    case DepthFormat::OrfdDense: return "orfd";
  }
  return "?";
}

DepthFormat parse_depth_format(const std::string& s) {
  if (s == "kitti") return DepthFormat::KittiU16;
  if (s == "orfd") return DepthFormat::OrfdDense;
  fail(ErrorCategory::InvalidArgument, "depth format '{}': expected kitti (16-bit mm) or orfd (16-bit m x 256)", s);
}

Frame LoadedFrame::frame() const {
  Frame f;
  f.bgr = bgr;
  if (lidar) {
    f.points = points;
    f.velo_to_image = kitti_calib->velo_to_image();
  }
  f.depth_mm = depth_mm;
  if (kitti_calib) f.camera = pipeline::CameraIntrinsics::from_kitti(*kitti_calib);
  else if (orfd_calib) f.camera = pipeline::CameraIntrinsics::from_orfd(*orfd_calib);
  f.empty_geometry = empty_geometry;
  return f;
}

namespace {

// The calib's principal point must lie in the middle half of the image in both axes (KITTI: about
// (610, 173) in 1242x375; ORFD: (625, 376) in 1280x720). An image of another size than the calib
// was made for (a resized or cropped frame, another camera's calib) puts it elsewhere, and every
// projected point, ground distance and steering command would be wrong without a visible fault.
void check_image_matches_calib(const FrameFiles& files, const LoadedFrame& f) {
  const auto k = f.kitti_calib ? pipeline::CameraIntrinsics::from_kitti(*f.kitti_calib)
                               : pipeline::CameraIntrinsics::from_orfd(*f.orfd_calib);
  const double W = f.bgr.cols, H = f.bgr.rows;
  const bool ok = k.cx >= 0.25 * W && k.cx <= 0.75 * W && k.cy >= 0.25 * H && k.cy <= 0.75 * H;
  if (!ok)
    fail(ErrorCategory::InvalidArgument,
         "image '{}' is {}x{} (W x H) but calib '{}' has its principal point at ({:.1f}, {:.1f}), outside the middle "
         "half of that image: the image does not match the calib (resized, cropped, or another camera's calib)",
         files.rgb.string(), f.bgr.cols, f.bgr.rows, files.calib.string(), k.cx, k.cy);
}

}  // namespace

LoadedFrame load_frame(const FrameFiles& files) {
  if (files.rgb.empty()) fail(ErrorCategory::InvalidArgument, "frame: no camera image given");
  LoadedFrame f;
  f.id = files.id.empty() ? files.rgb.stem().string() : files.id;
  f.bgr = pipeline::read_image_bgr(files.rgb);
  f.empty_geometry = files.empty_geometry;
  if (!files.calib.empty()) {
    // KITTI (P2, R0_rect, Tr_velo_to_cam) or ORFD (cam_K, cam_RT, lidar_R, lidar_T), by the keys present.
    const auto keys = pipeline::read_calib_file(files.calib);
    if (keys.count("cam_K")) f.orfd_calib = pipeline::read_orfd_calib(files.calib);
    else if (keys.count("P2")) f.kitti_calib = pipeline::read_kitti_calib(files.calib);
    else
      fail(ErrorCategory::Io, "calib '{}': neither a KITTI calib (key P2 missing) nor an ORFD calib (key cam_K missing)",
           files.calib.string());
  }
  if (f.kitti_calib || f.orfd_calib) check_image_matches_calib(files, f);
  if (!files.lidar.empty()) {
    if (!f.kitti_calib)
      fail(ErrorCategory::InvalidArgument, "LiDAR scan '{}' needs a KITTI calib file (P2, R0_rect, Tr_velo_to_cam){}",
           files.lidar.string(), files.calib.empty() ? "" : fmt::format("; '{}' is an ORFD calib", files.calib.string()));
    f.points = pipeline::read_kitti_velodyne(files.lidar);
    if (f.points.empty())
      fail(ErrorCategory::Io, "LiDAR scan '{}' is empty (0 points): no geometry for the frame", files.lidar.string());
    f.lidar = true;
  }
  if (!files.depth.empty()) {
    f.depth_mm = files.depth_format == DepthFormat::OrfdDense ? pipeline::read_orfd_dense_depth(files.depth)
                                                              : pipeline::read_kitti_depth_u16(files.depth);
    if (f.depth_mm.size() != f.bgr.size())
      fail(ErrorCategory::Io, "depth '{}' is {}x{} but image '{}' is {}x{} (W x H); they must come from one camera",
           files.depth.string(), f.depth_mm.cols, f.depth_mm.rows, files.rgb.string(), f.bgr.cols, f.bgr.rows);
  }
  return f;
}

void write_raw_f32(const std::filesystem::path& file, const float* data, size_t count) {
  std::ofstream o(file, std::ios::binary);
  if (!o) fail(ErrorCategory::Io, "cannot open '{}' for writing", file.string());
  o.write(reinterpret_cast<const char*>(data), std::streamsize(count * sizeof(float)));
  o.close();  // a full disk shows at the final flush
  if (!o) fail(ErrorCategory::Io, "cannot write '{}' ({} bytes; disk full?)", file.string(), count * sizeof(float));
}

namespace {

void make_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    fail(ErrorCategory::Io, "output directory '{}': cannot create ({})", dir.string(), ec ? ec.message() : "not a directory");
}

// depth3 at camera resolution, planar 3 x H x W.
std::vector<float> depth3_planar(const cv::Mat& depth_mm, const pipeline::Depth3Options& o) {
  const cv::Mat e = pipeline::encode_depth3(depth_mm, o);
  const size_t plane = e.total();
  std::vector<float> v(3 * plane);
  for (int y = 0; y < e.rows; ++y) {
    const cv::Vec3f* r = e.ptr<cv::Vec3f>(y);
    for (int x = 0; x < e.cols; ++x)
      for (int c = 0; c < 3; ++c) v[size_t(c) * plane + size_t(y) * size_t(e.cols) + size_t(x)] = r[x][c];
  }
  return v;
}

cv::Mat camera_adi(const LoadedFrame& frame, const Pipeline& p) {
  const cv::Mat& a = p.last_adi();
  if (!a.empty()) return a;
  return cv::Mat::zeros(frame.bgr.size(), CV_32F);  // empty geometry
}

// Files written by one call; unless dismissed, removes them all (a failed write leaves no set of
// partial files that looks complete).
class WrittenFiles {
 public:
  std::vector<std::filesystem::path> paths;
  ~WrittenFiles() {
    if (done_) return;
    std::error_code ec;
    for (const auto& p : paths)
      if (std::filesystem::is_regular_file(p, ec)) std::filesystem::remove(p, ec);
  }
  std::vector<std::filesystem::path> keep() {
    done_ = true;
    return paths;
  }

 private:
  bool done_ = false;
};

}  // namespace

std::vector<std::filesystem::path> write_segment_outputs(const std::filesystem::path& dir, const LoadedFrame& frame,
                                                         const Result& r, const Pipeline& p) {
  make_dir(dir);
  WrittenFiles written;
  auto& out = written.paths;
  auto png = [&](const char* name, const cv::Mat& m) {
    out.push_back(dir / name);
    pipeline::write_png(out.back(), m);
  };
  png("mask.png", r.mask);
  out.push_back(dir / "prob.png");
  pipeline::write_probability_png(out.back(), r.prob);
  png("heatmap.png", r.heatmap.empty() ? pipeline::confidence_heatmap(r.prob_input, r.camera_size) : r.heatmap);
  png("overlay.png", pipeline::draw_path(pipeline::overlay_mask(frame.bgr, r.mask), r.path, r.command));
  if (r.geometry == GeometryKind::Adi) {
    cv::Mat u8;
    camera_adi(frame, p).convertTo(u8, CV_8U, 255.0);
    png("adi.png", u8);
  } else {
    const cv::Mat d = frame.depth_mm.empty() ? cv::Mat::zeros(frame.bgr.size(), CV_32F) : frame.depth_mm;
    cv::Mat u8;
    pipeline::encode_depth3(d, p.options().depth3).convertTo(u8, CV_8UC3, 127.5, 127.5);
    png("depth3.png", u8);
  }
  out.push_back(dir / "path.json");
  pipeline::write_path_json(out.back(), r.path, r.command, p.options().path_options, p.options().pursuit);
  return written.keep();
}

std::vector<std::filesystem::path> dump_inputs(const std::filesystem::path& dir, const LoadedFrame& frame,
                                               const Result& r, const Pipeline& p) {
  make_dir(dir);
  WrittenFiles written;
  auto& out = written.paths;
  if (r.geometry == GeometryKind::Adi) {
    cv::Mat a = camera_adi(frame, p);
    if (!a.isContinuous()) a = a.clone();
    out.push_back(dir / "adi.f32");
    write_raw_f32(out.back(), a.ptr<float>(), a.total());
  } else {
    const cv::Mat d = frame.depth_mm.empty() ? cv::Mat::zeros(frame.bgr.size(), CV_32F) : frame.depth_mm;
    const auto v = depth3_planar(d, p.options().depth3);
    out.push_back(dir / "depth3.f32");
    write_raw_f32(out.back(), v.data(), v.size());
  }
  for (const std::string& name : {p.options().rgb_input, p.options().geo_input}) {
    const auto in = p.last_input(name);
    out.push_back(dir / (name + ".f32"));
    write_raw_f32(out.back(), in.data(), in.size());
  }
  return written.keep();
}

}  // namespace vilrt
