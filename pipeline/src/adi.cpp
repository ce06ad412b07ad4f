#include "vilrt/pipeline/adi.h"

#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace vilrt::pipeline {
namespace {

void check_options(const AdiOptions& o) {
  if (o.interp_radius < 0 || o.grad_radius < 0 || !(o.gaussian_sigma > 0) || !(o.gain > 0) || o.num_threads < 0)
    fail(ErrorCategory::InvalidArgument,
         "ADI options: interp_radius {} / grad_radius {} must be >= 0, gaussian_sigma {} and gain {} > 0, "
         "num_threads {} >= 0",
         o.interp_radius, o.grad_radius, o.gaussian_sigma, o.gain, o.num_threads);
}

}  // namespace

SparseHeight project_to_sparse_height(std::span<const LidarPoint> points, const Eigen::Matrix<double, 3, 4>& M,
                                      cv::Size size, const AdiOptions& options) {
  check_options(options);
  if (size.width <= 0 || size.height <= 0)
    fail(ErrorCategory::InvalidArgument, "ADI: image size {}x{} is empty", size.width, size.height);
  SparseHeight out;
  out.z = cv::Mat::zeros(size, CV_32F);
  out.mask = cv::Mat::zeros(size, CV_8U);
  out.points_in = static_cast<int>(points.size());
  const int W = size.width, H = size.height;
  std::vector<double> best(static_cast<std::size_t>(W) * H, std::numeric_limits<double>::infinity());
  float* zp = out.z.ptr<float>();
  std::uint8_t* mp = out.mask.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const LidarPoint& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      fail(ErrorCategory::InvalidArgument, "ADI: point {} has a non-finite coordinate ({}, {}, {})", i, p.x, p.y, p.z);
    const double x = p.x, y = p.y, z = p.z;
    if (!(x >= options.min_forward_m)) {
      ++out.dropped_near;
      continue;
    }
    const double hx = M(0, 0) * x + M(0, 1) * y + M(0, 2) * z + M(0, 3);
    const double hy = M(1, 0) * x + M(1, 1) * y + M(1, 2) * z + M(1, 3);
    const double hz = M(2, 0) * x + M(2, 1) * y + M(2, 2) * z + M(2, 3);
    if (!(hz > 0)) {
      ++out.dropped_behind;
      continue;
    }
    const double u = std::round(hx / hz), v = std::round(hy / hz);
    if (!(u >= 0 && u < W && v >= 0 && v < H)) {
      ++out.dropped_outside;
      continue;
    }
    const std::size_t idx = static_cast<std::size_t>(v) * W + static_cast<std::size_t>(u);
    const double range = std::sqrt(x * x + y * y + z * z);
    if (range < best[idx]) {  // strict: ties keep the earlier point
      best[idx] = range;
      zp[idx] = p.z;
      mp[idx] = 1;
    }
  }
  out.pixels_observed = cv::countNonZero(out.mask);
  return out;
}

// Scatter form of the IDW sums: every observed pixel q adds w_pq and w_pq z_q to the pixels of
// its window. With sparse LiDAR (a few % of pixels observed) this costs #observed * 441 per sum
// and, unlike filter2D (which switches to a DFT for a 21x21 kernel), gives an exact Z_p = 0 where
// no neighbour is valid. Rows are split into bands, one per thread; each thread writes only its band.
DenseHeight interpolate_heights(const SparseHeight& sparse, const AdiOptions& options) {
  check_options(options);
  const cv::Mat& z = sparse.z;
  const cv::Mat& m = sparse.mask;
  if (z.type() != CV_32F || m.type() != CV_8U || z.size() != m.size() || z.empty())
    fail(ErrorCategory::InvalidArgument, "ADI interpolation: expected CV_32F heights and CV_8U mask of one size");
  const int H = z.rows, W = z.cols, R = options.interp_radius, K = 2 * R + 1;
  std::vector<float> w(static_cast<std::size_t>(K) * K);
  for (int dy = -R; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx)
      w[(dy + R) * K + dx + R] = static_cast<float>(1.0 / std::max(std::sqrt(double(dx * dx + dy * dy)), 1.0));

  // Observed pixels per row (row-major order).
  std::vector<int> row_start(H + 1, 0);
  std::vector<int> cols;
  cols.reserve(static_cast<std::size_t>(sparse.pixels_observed > 0 ? sparse.pixels_observed : 1024));
  for (int y = 0; y < H; ++y) {
    row_start[y] = static_cast<int>(cols.size());
    const std::uint8_t* mr = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x)
      if (mr[x]) cols.push_back(x);
  }
  row_start[H] = static_cast<int>(cols.size());

  cv::Mat num = cv::Mat::zeros(H, W, CV_32F), den = cv::Mat::zeros(H, W, CV_32F);
  detail::parallel_ranges(H, detail::resolve_threads(options.num_threads), [&](int r0, int r1) {
    for (int qy = std::max(0, r0 - R); qy < std::min(H, r1 + R); ++qy) {
      const float* zr = z.ptr<float>(qy);
      const int y0 = std::max(r0, qy - R), y1 = std::min(r1 - 1, qy + R);
      for (int i = row_start[qy]; i < row_start[qy + 1]; ++i) {
        const int qx = cols[i];
        const float zq = zr[qx];
        const int x0 = std::max(0, qx - R), x1 = std::min(W - 1, qx + R);
        for (int py = y0; py <= y1; ++py) {
          const float* wr = &w[(py - qy + R) * K + (x0 - qx + R)];
          float* nr = num.ptr<float>(py) + x0;
          float* dr = den.ptr<float>(py) + x0;
          const int n = x1 - x0 + 1;
          for (int j = 0; j < n; ++j) {
            dr[j] += wr[j];
            nr[j] += wr[j] * zq;
          }
        }
      }
    }
  });

  DenseHeight out;
  out.z = cv::Mat::zeros(H, W, CV_32F);
  out.valid = cv::Mat::zeros(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const float* zr = z.ptr<float>(y);
    const std::uint8_t* mr = m.ptr<std::uint8_t>(y);
    const float* nr = num.ptr<float>(y);
    const float* dr = den.ptr<float>(y);
    float* oz = out.z.ptr<float>(y);
    std::uint8_t* ov = out.valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      if (mr[x]) {
        oz[x] = zr[x];
        ov[x] = 1;
      } else if (dr[x] > 0) {
        oz[x] = nr[x] / dr[x];
        ov[x] = 1;
      }
    }
  }
  return out;
}

// sqrt(gx^2 + gy^2) = |z_q - z_p| * c(dx, dy) with c = sqrt([dx != 0]/dx^2 + [dy != 0]/dy^2), so
// a_p = sum_o v_{p+o} |z_{p+o} - z_p| c(o) / sum_o v_{p+o}. Computed per row on zero-padded
// buffers (outside = invalid), one pass per offset over a contiguous row (vectorisable).
cv::Mat altitude_gradient(const DenseHeight& dense, const AdiOptions& options) {
  check_options(options);
  const cv::Mat& z = dense.z;
  const cv::Mat& valid = dense.valid;
  if (z.type() != CV_32F || valid.type() != CV_8U || z.size() != valid.size() || z.empty())
    fail(ErrorCategory::InvalidArgument, "ADI gradient: expected CV_32F heights and CV_8U validity of one size");
  const int H = z.rows, W = z.cols, R = options.grad_radius;
  cv::Mat vf;
  valid.convertTo(vf, CV_32F);
  cv::Mat zpad, vpad;
  cv::copyMakeBorder(z, zpad, R, R, R, R, cv::BORDER_CONSTANT, 0);
  cv::copyMakeBorder(vf, vpad, R, R, R, R, cv::BORDER_CONSTANT, 0);
  struct Off {
    int dx, dy;
    float c;
  };
  std::vector<Off> offs;
  for (int dy = -R; dy <= R; ++dy)
    for (int dx = -R; dx <= R; ++dx) {
      double c2 = (dx != 0 ? 1.0 / (dx * dx) : 0.0) + (dy != 0 ? 1.0 / (dy * dy) : 0.0);
      offs.push_back({dx, dy, static_cast<float>(std::sqrt(c2))});
    }
  cv::Mat a = cv::Mat::zeros(H, W, CV_32F);
  detail::parallel_ranges(H, detail::resolve_threads(options.num_threads), [&](int r0, int r1) {
    std::vector<float> sum(W), cnt(W);
    for (int y = r0; y < r1; ++y) {
      std::fill(sum.begin(), sum.end(), 0.f);
      std::fill(cnt.begin(), cnt.end(), 0.f);
      const float* zc = zpad.ptr<float>(y + R) + R;
      for (const Off& o : offs) {
        const float* zq = zpad.ptr<float>(y + R + o.dy) + R + o.dx;
        const float* vq = vpad.ptr<float>(y + R + o.dy) + R + o.dx;
        const float c = o.c;
        for (int x = 0; x < W; ++x) {
          sum[x] += vq[x] * std::fabs(zq[x] - zc[x]) * c;
          cnt[x] += vq[x];
        }
      }
      const std::uint8_t* vr = valid.ptr<std::uint8_t>(y);
      float* ar = a.ptr<float>(y);
      for (int x = 0; x < W; ++x) ar[x] = vr[x] ? sum[x] / cnt[x] : 0.f;
    }
  });
  return a;
}

cv::Mat normalize_gradient(const cv::Mat& a, const AdiOptions& options) {
  check_options(options);
  if (a.type() != CV_32F || a.empty()) fail(ErrorCategory::InvalidArgument, "ADI normalisation: expected CV_32F map");
  float amin = std::numeric_limits<float>::infinity();
  for (int y = 0; y < a.rows; ++y) {
    const float* r = a.ptr<float>(y);
    for (int x = 0; x < a.cols; ++x)
      if (r[x] > 0 && r[x] < amin) amin = r[x];
  }
  if (!std::isfinite(amin)) return cv::Mat::zeros(a.size(), CV_32F);  // P empty
  const float gain = static_cast<float>(options.gain);
  cv::Mat s(a.size(), CV_32F);
  for (int y = 0; y < a.rows; ++y) {
    const float* r = a.ptr<float>(y);
    float* o = s.ptr<float>(y);
    for (int x = 0; x < a.cols; ++x) o[x] = r[x] > 0 ? std::sqrt(gain * (r[x] - amin)) : 0.f;
  }
  const int k = 2 * static_cast<int>(std::ceil(3.0 * options.gaussian_sigma)) + 1;
  cv::Mat g;
  cv::GaussianBlur(s, g, cv::Size(k, k), options.gaussian_sigma, options.gaussian_sigma, cv::BORDER_REFLECT_101);
  cv::min(cv::max(g, 0.0), 1.0, g);
  return g;
}

cv::Mat compute_adi(std::span<const LidarPoint> points, const KittiCalib& calib, cv::Size image_size,
                    const AdiOptions& options) {
  SparseHeight sparse = project_to_sparse_height(points, calib.velo_to_image(), image_size, options);
  DenseHeight dense = interpolate_heights(sparse, options);
  cv::Mat a = altitude_gradient(dense, options);
  return normalize_gradient(a, options);
}

PlanarTensor adi_to_tensor(const cv::Mat& adi, cv::Size input_size, const ChannelNormalization& norm) {
  if (adi.type() != CV_32F || adi.empty()) fail(ErrorCategory::InvalidArgument, "ADI tensor: expected a CV_32F ADI");
  if (input_size.width <= 0 || input_size.height <= 0)
    fail(ErrorCategory::InvalidArgument, "ADI tensor: input size {}x{} is empty", input_size.width, input_size.height);
  cv::Mat r;
  if (adi.size() == input_size)
    r = adi;
  else
    cv::resize(adi, r, input_size, 0, 0, cv::INTER_LINEAR);
  PlanarTensor t;
  t.channels = 3;
  t.height = input_size.height;
  t.width = input_size.width;
  t.data.resize(3 * t.plane_size());
  for (int c = 0; c < 3; ++c) {
    const float mean = norm.mean[c], inv = 1.0f / norm.stddev[c];
    float* out = t.plane(c);
    for (int y = 0; y < r.rows; ++y) {
      const float* row = r.ptr<float>(y);
      for (int x = 0; x < r.cols; ++x) *out++ = (row[x] - mean) * inv;
    }
  }
  return t;
}

}  // namespace vilrt::pipeline
