// The geometry encoders on numpy arrays: ADI (altitude difference image) from a LiDAR scan and
// depth3 from a depth image (pipeline/adi.h, depth3.h), plus the file readers / PNG writer they need.

#include <array>
#include <filesystem>

#include "bindings.h"
#include "vilrt/error.h"
#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/lidar.h"
#include "vilrt/pipeline/postprocess.h"
#include "vilrt/api/frame_io.h"

namespace vilrt::py {

namespace {

std::vector<pipeline::LidarPoint> points_from(const pyb::handle& obj) {
  auto a = pyb::array::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(1) != 4 || a.dtype().kind() != 'f')
    fail(ErrorCategory::InvalidArgument, "points: expected an N x 4 float array (x, y, z, reflectance){}",
         a ? fmt::format(", got {} {}", std::string(pyb::str(a.dtype())), shape_text(a)) : std::string());
  auto c = pyb::array_t<float, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
  std::vector<pipeline::LidarPoint> pts(static_cast<size_t>(c.shape(0)));
  const float* p = c.data();
  for (size_t i = 0; i < pts.size(); ++i) pts[i] = {p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]};
  return pts;
}

Eigen::Matrix<double, 3, 4> projection_from(const pyb::handle& obj) {
  auto a = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 4) {
    PyErr_Clear();
    fail(ErrorCategory::InvalidArgument, "velo_to_image: expected a 3 x 4 projection matrix (vilrt.read_velo_to_image)");
  }
  Eigen::Matrix<double, 3, 4> m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = a.at(r, c);
  return m;
}

cv::Size size_from(const std::pair<int, int>& hw, const char* what) {
  if (hw.first <= 0 || hw.second <= 0)
    fail(ErrorCategory::InvalidArgument, "{}: ({}, {}) (expected positive (height, width))", what, hw.first, hw.second);
  return {hw.second, hw.first};
}

pyb::array planar_to_array(const pipeline::PlanarTensor& t) {
  pyb::array_t<float> a({pyb::ssize_t{t.channels}, pyb::ssize_t{t.height}, pyb::ssize_t{t.width}});
  std::copy(t.data.begin(), t.data.end(), a.mutable_data());
  return a;
}

pipeline::ChannelNormalization norm_from(const std::array<float, 3>& mean, const std::array<float, 3>& std_) {
  return {mean, std_};
}

// A depth image in millimetres (H x W uint16 or float32), checked, as a C-contiguous array (the input
// itself, or one copy); array_to_mat views it, so it must outlive the Mat's use.
pyb::array depth_mm_array(const pyb::handle& depth_mm) {
  auto a = pyb::array::ensure(depth_mm);
  if (!a || a.ndim() != 2 || !(a.dtype().is(pyb::dtype::of<uint16_t>()) || a.dtype().is(pyb::dtype::of<float>())))
    fail(ErrorCategory::InvalidArgument, "depth_mm: expected an H x W uint16 or float32 array (millimetres)");
  return pyb::array::ensure(a, pyb::array::c_style);
}

}  // namespace

void register_encoders(pyb::module_& m) {
  m.def("read_kitti_velodyne", [](const std::filesystem::path& p) {
        const auto pts = pipeline::read_kitti_velodyne(p);
        pyb::array_t<float> a({static_cast<pyb::ssize_t>(pts.size()), pyb::ssize_t{4}});
        float* d = a.mutable_data();
        for (size_t i = 0; i < pts.size(); ++i) {
          d[4 * i] = pts[i].x; d[4 * i + 1] = pts[i].y; d[4 * i + 2] = pts[i].z; d[4 * i + 3] = pts[i].reflectance;
        }
        return a;
      }, pyb::arg("path"), "A KITTI velodyne .bin as an N x 4 float32 array (x, y, z, reflectance).");

  m.def("read_velo_to_image", [](const std::filesystem::path& p) {
        const auto m34 = pipeline::read_kitti_calib(p).velo_to_image();
        pyb::array_t<double> a({3, 4});
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c) a.mutable_at(r, c) = m34(r, c);
        return a;
      }, pyb::arg("calib_path"), "P2 * R0_rect * Tr_velo_to_cam of a KITTI calib file (3 x 4 float64).");

  m.def("compute_adi",
        [](const pyb::handle& points, const pyb::handle& velo_to_image, std::pair<int, int> image_size,
           double min_forward_m, int interp_radius, int grad_radius, double gain, double gaussian_sigma, int threads) {
          pipeline::AdiOptions o;
          o.min_forward_m = min_forward_m;
          o.interp_radius = interp_radius;
          o.grad_radius = grad_radius;
          o.gain = gain;
          o.gaussian_sigma = gaussian_sigma;
          o.num_threads = threads;
          const auto pts = points_from(points);
          const auto proj = projection_from(velo_to_image);
          const cv::Size size = size_from(image_size, "image_size");
          cv::Mat adi;
          {
            pyb::gil_scoped_release nogil;
            pipeline::AdiComputer c(o);
            adi = c.compute(pts, proj, size).clone();
          }
          return mat_to_array(adi);
        },
        pyb::arg("points"), pyb::arg("velo_to_image"), pyb::arg("image_size"), pyb::kw_only(),
        pyb::arg("min_forward_m") = 5.0, pyb::arg("interp_radius") = 10, pyb::arg("grad_radius") = 3,
        pyb::arg("gain") = 20.0, pyb::arg("gaussian_sigma") = 2.0, pyb::arg("threads") = 2,
        "ADI (H x W float32 in [0, 1]) of a LiDAR scan at camera resolution image_size = (height, width).");

  m.def("adi_to_tensor",
        [](const pyb::handle& adi, std::pair<int, int> input_size, std::array<float, 3> mean, std::array<float, 3> std_) {
          auto a = as_f32(adi, "adi");
          if (a.ndim() != 2) fail(ErrorCategory::InvalidArgument, "adi: shape {} (expected H x W)", shape_text(a));
          const cv::Mat m = array_to_mat(a, "adi");
          return planar_to_array(pipeline::adi_to_tensor(m, size_from(input_size, "input_size"), norm_from(mean, std_)));
        },
        pyb::arg("adi"), pyb::arg("input_size"), pyb::kw_only(),
        pyb::arg("mean") = std::array<float, 3>{0.485f, 0.456f, 0.406f},
        pyb::arg("std") = std::array<float, 3>{0.229f, 0.224f, 0.225f},
        "The geo network input (3 x h x w float32): bilinear resize, 3 channels, (A - mean) / std.");

  m.def("encode_depth3",
        [](const pyb::handle& depth_mm, double max_depth_mm) {
          pipeline::Depth3Options o;
          o.max_depth_mm = max_depth_mm;
          return mat_to_array(pipeline::encode_depth3(array_to_mat(depth_mm_array(depth_mm), "depth_mm"), o));
        },
        pyb::arg("depth_mm"), pyb::kw_only(), pyb::arg("max_depth_mm") = 12000.0,
        "depth3 (H x W x 3 float32 in [-1, 1]: D_n, M, inverse depth) of a depth image in millimetres.");

  m.def("depth3_to_tensor",
        [](const pyb::handle& depth_mm, std::pair<int, int> input_size, double max_depth_mm) {
          pipeline::Depth3Options o;
          o.max_depth_mm = max_depth_mm;
          return planar_to_array(pipeline::depth3_to_tensor(array_to_mat(depth_mm_array(depth_mm), "depth_mm"), size_from(input_size, "input_size"), o));
        },
        pyb::arg("depth_mm"), pyb::arg("input_size"), pyb::kw_only(), pyb::arg("max_depth_mm") = 12000.0,
        "The geo network input (3 x h x w float32) of a depth image: nearest resize, then depth3.");

  m.def("read_image", [](const std::filesystem::path& p) { return mat_to_array(pipeline::read_image_bgr(p)); },
        pyb::arg("path"), "An 8-bit colour image file as an H x W x 3 uint8 BGR array (as cv2.imread).");

  m.def("write_png", [](const std::filesystem::path& p, const pyb::array& image) {
        auto c = pyb::array::ensure(image, pyb::array::c_style);
        if (!c) fail(ErrorCategory::InvalidArgument, "write_png: expected a numpy array");
        pipeline::write_png(p, array_to_mat(c, "write_png"));
      }, pyb::arg("path"), pyb::arg("image"),
      "Writes an H x W (grey) or H x W x 3 (BGR) uint8 / uint16 array as a PNG file.");

  m.def("read_depth", [](const std::filesystem::path& p, const std::string& format) {
        const cv::Mat d = parse_depth_format(format) == DepthFormat::OrfdDense ? pipeline::read_orfd_dense_depth(p)
                                                                               : pipeline::read_kitti_depth_u16(p);
        return mat_to_array(d);
      }, pyb::arg("path"), pyb::arg("format") = "kitti",
      "A 16-bit depth PNG as H x W float32 millimetres (format 'kitti': mm, 'orfd': m x 256).");
}

}  // namespace vilrt::py
