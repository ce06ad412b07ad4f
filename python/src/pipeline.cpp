// vilrt.Pipeline: whole frames (camera image + LiDAR scan or depth) -> mask, probability, overlay,
// centre path, (v, omega) command and the latency breakdown, on the embedding API's Pipeline.
// Images are numpy arrays in OpenCV order (H x W x 3 uint8 BGR, as cv2.imread gives) or file paths.

#include <filesystem>
#include <mutex>
#include <optional>
#include <variant>

#include "bindings.h"
#include "vilrt/error.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/lidar.h"
#include "vilrt/pipeline/postprocess.h"
#include "vilrt/vilrt.h"

namespace vilrt::py {

namespace {

struct PyPipeline {
  std::unique_ptr<Pipeline> pipe;
  std::mutex busy;
};

bool is_path(const pyb::handle& h) {
  return pyb::isinstance<pyb::str>(h) || pyb::hasattr(h, "__fspath__");
}

std::filesystem::path to_path(const pyb::handle& h) {
  return std::filesystem::path(pyb::str(pyb::module_::import("os").attr("fspath")(h)).cast<std::string>());
}

// The frame's buffers: owned here, or numpy arrays kept alive in `keep`.
struct FrameData {
  LoadedFrame f;
  std::vector<pyb::object> keep;
};

void load_calib(FrameData& d, const std::filesystem::path& calib) {
  const auto keys = pipeline::read_calib_file(calib);
  if (keys.count("cam_K")) d.f.orfd_calib = pipeline::read_orfd_calib(calib);
  else if (keys.count("P2")) d.f.kitti_calib = pipeline::read_kitti_calib(calib);
  else fail(ErrorCategory::Io, "calib '{}': neither a KITTI calib (key P2 missing) nor an ORFD calib (key cam_K missing)",
            calib.string());
}

FrameData make_frame(const pyb::handle& rgb, const pyb::handle& lidar, const pyb::handle& calib,
                     const pyb::handle& depth, const std::string& depth_format) {
  FrameData d;
  if (rgb.is_none()) fail(ErrorCategory::InvalidArgument, "segment: rgb (image path or H x W x 3 uint8 BGR array) is required");
  if (is_path(rgb)) {
    d.f.bgr = pipeline::read_image_bgr(to_path(rgb));
  } else {
    auto a = pyb::array::ensure(rgb);
    if (!a || !a.dtype().is(pyb::dtype::of<uint8_t>()) || a.ndim() != 3 || a.shape(2) != 3)
      fail(ErrorCategory::InvalidArgument, "segment: rgb must be an image path or an H x W x 3 uint8 (BGR) array{}",
           a ? fmt::format(", got {} {}", std::string(pyb::str(a.dtype())), shape_text(a)) : std::string());
    auto c = pyb::array_t<uint8_t, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
    d.keep.push_back(c);
    d.f.bgr = array_to_mat(c, "rgb");
  }
  if (!calib.is_none()) load_calib(d, to_path(calib));
  if (!lidar.is_none()) {
    if (!d.f.kitti_calib)
      fail(ErrorCategory::InvalidArgument, "segment: a LiDAR scan needs calib= a KITTI calib file (P2, R0_rect, Tr_velo_to_cam)");
    if (is_path(lidar)) {
      d.f.points = pipeline::read_kitti_velodyne(to_path(lidar));
    } else {
      auto a = pyb::array::ensure(lidar);
      if (!a || a.ndim() != 2 || a.shape(1) != 4 || a.dtype().kind() != 'f')
        fail(ErrorCategory::InvalidArgument, "segment: lidar must be a .bin path or an N x 4 float array (x, y, z, reflectance){}",
             a ? fmt::format(", got {} {}", std::string(pyb::str(a.dtype())), shape_text(a)) : std::string());
      auto c = pyb::array_t<float, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
      const float* p = c.data();
      d.f.points.resize(static_cast<size_t>(c.shape(0)));
      for (size_t i = 0; i < d.f.points.size(); ++i)
        d.f.points[i] = {p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]};
    }
    d.f.lidar = true;
  }
  if (!depth.is_none()) {
    if (is_path(depth)) {
      const auto fmt_ = parse_depth_format(depth_format);
      d.f.depth_mm = fmt_ == DepthFormat::OrfdDense ? pipeline::read_orfd_dense_depth(to_path(depth))
                                                    : pipeline::read_kitti_depth_u16(to_path(depth));
    } else {
      auto a = pyb::array::ensure(depth);
      if (!a || a.ndim() != 2 || !(a.dtype().is(pyb::dtype::of<uint16_t>()) || a.dtype().is(pyb::dtype::of<float>())))
        fail(ErrorCategory::InvalidArgument, "segment: depth must be a 16-bit PNG path or an H x W uint16 / float32 array in millimetres{}",
             a ? fmt::format(", got {} {}", std::string(pyb::str(a.dtype())), shape_text(a)) : std::string());
      auto c = pyb::array::ensure(a, pyb::array::c_style);
      d.keep.push_back(c);
      d.f.depth_mm = array_to_mat(c, "depth");
    }
    if (d.f.depth_mm.size() != d.f.bgr.size())
      fail(ErrorCategory::InvalidArgument, "segment: depth is {}x{} but the image is {}x{} (W x H); they must come from one camera",
           d.f.depth_mm.cols, d.f.depth_mm.rows, d.f.bgr.cols, d.f.bgr.rows);
  }
  return d;
}

pyb::dict latency_dict(const Latency& l) {
  pyb::dict d;
  d["preprocess_ms"] = l.preprocess_ms;
  d["geometry_ms"] = l.geometry_ms;
  d["rgb_ms"] = l.rgb_ms;
  d["upload_ms"] = l.upload_ms;
  d["model_ms"] = l.model_ms;
  d["download_ms"] = l.download_ms;
  d["postprocess_ms"] = l.postprocess_ms;
  d["total_ms"] = l.total_ms;
  d["transfers_measured"] = l.transfers_measured;
  return d;
}

pyb::dict command_dict(const pipeline::DriveCommand& c) {
  pyb::dict d;
  d["valid"] = c.valid;
  d["v"] = c.v;
  d["omega"] = c.omega;
  d["curvature"] = c.curvature;
  d["reached_lookahead"] = c.reached_lookahead;
  d["target_forward_m"] = c.target.forward_m;
  d["target_left_m"] = c.target.left_m;
  d["target_u"] = c.target_u;
  d["target_v"] = c.target_v;
  return d;
}

// N x 5 float64: row, left, right, raw centre, smoothed centre (bottom-up).
pyb::array path_array(const pipeline::CenterPath& p) {
  pyb::array_t<double> a({static_cast<pyb::ssize_t>(p.points.size()), pyb::ssize_t{5}});
  auto v = a.mutable_unchecked<2>();
  for (size_t i = 0; i < p.points.size(); ++i) {
    const auto& q = p.points[i];
    v(i, 0) = q.row; v(i, 1) = q.left; v(i, 2) = q.right; v(i, 3) = q.raw_u; v(i, 4) = q.u;
  }
  return a;
}

GeometryKind parse_geometry(const std::string& g) {
  if (g == "auto") return GeometryKind::Auto;
  if (g == "adi") return GeometryKind::Adi;
  if (g == "depth3") return GeometryKind::Depth3;
  fail(ErrorCategory::InvalidArgument, "Pipeline: geometry '{}' (expected 'auto', 'adi' or 'depth3')", g);
}

}  // namespace

void register_pipeline(pyb::module_& m) {
  pyb::class_<PyPipeline>(m, "Pipeline", "Frames -> drivable-area mask, path and drive command (one stream).")
      .def(pyb::init([](const std::filesystem::path& plan, const std::string& backend, int threads,
                        const std::string& geometry, float threshold, bool heatmap, int adi_threads) {
             PipelineOptions po;
             po.geometry = parse_geometry(geometry);
             po.threshold = threshold;
             po.heatmap = heatmap;
             po.adi.num_threads = adi_threads;
             rt::EngineOptions eo;
             if (backend != "auto" && backend != "cpu" && backend != "vulkan")
               fail(ErrorCategory::InvalidArgument, "Pipeline: backend '{}' (expected 'auto', 'cpu' or 'vulkan')", backend);
             eo.backend = backend;
             eo.threads = threads;
             eo.log_config = false;
             pyb::gil_scoped_release nogil;
             auto p = std::make_unique<PyPipeline>();
             p->pipe = std::make_unique<Pipeline>(Pipeline::open(plan, po, eo));
             return p;
           }),
           pyb::arg("plan"), pyb::kw_only(), pyb::arg("backend") = "auto", pyb::arg("threads") = 0,
           pyb::arg("geometry") = "auto", pyb::arg("threshold") = 0.5f, pyb::arg("heatmap") = true,
           pyb::arg("adi_threads") = 2)
      .def(
          "segment",
          [](PyPipeline& p, const pyb::object& rgb, const pyb::object& lidar, const pyb::object& calib,
             const pyb::object& depth, const std::string& depth_format) {
            FrameData d = make_frame(rgb, lidar, calib, depth, depth_format);
            Result r;
            cv::Mat overlay;
            {
              pyb::gil_scoped_release nogil;
              std::lock_guard<std::mutex> lock(p.busy);
              r = p.pipe->process(d.f.frame());
              overlay = pipeline::draw_path(pipeline::overlay_mask(d.f.bgr, r.mask), r.path, r.command);
            }
            pyb::object cls = pyb::module_::import("vilrt").attr("SegmentResult");
            return cls(pyb::arg("mask") = mat_to_array(r.mask), pyb::arg("prob") = mat_to_array(r.prob),
                       pyb::arg("prob_input") = mat_to_array(r.prob_input),
                       pyb::arg("heatmap") = r.heatmap.empty() ? pyb::object(pyb::none()) : mat_to_array(r.heatmap),
                       pyb::arg("overlay") = mat_to_array(overlay), pyb::arg("path") = path_array(r.path),
                       pyb::arg("command") = command_dict(r.command), pyb::arg("latency") = latency_dict(r.latency),
                       pyb::arg("geometry") = std::string(to_string(r.geometry)));
          },
          pyb::arg("rgb"), pyb::kw_only(), pyb::arg("lidar") = pyb::none(), pyb::arg("calib") = pyb::none(),
          pyb::arg("depth") = pyb::none(), pyb::arg("depth_format") = "kitti",
          "Segments one frame: rgb (path or H x W x 3 uint8 BGR), lidar (.bin path or N x 4 float32) with a "
          "KITTI calib path, or depth (16-bit PNG path or H x W uint16/float32 mm).")
      .def(
          "last_input",
          [](const PyPipeline& p, const std::string& name) {
            const auto s = p.pipe->last_input(name);
            const auto& info = p.pipe->engine().inputs()[p.pipe->engine().input_index(name)];
            std::vector<pyb::ssize_t> shape(info.shape.begin(), info.shape.end());
            pyb::array_t<float> a(shape);
            std::copy(s.begin(), s.end(), a.mutable_data());
            return a;
          },
          pyb::arg("name"), "The network input of the last segment() exactly as the model saw it (a copy).")
      .def("describe", [](const PyPipeline& p) { return p.pipe->describe(); })
      .def_property_readonly("input_size", [](const PyPipeline& p) {
        const cv::Size s = p.pipe->input_size();
        return pyb::make_tuple(s.height, s.width);
      });
}

}  // namespace vilrt::py
