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

// ---------------------------------------------------------------------------------------------
// Stage kernels writing into caller-owned buffers (cv::Mat::create reuses memory of the right
// size), so AdiComputer can run frame after frame without touching fresh pages.

struct AdiComputer::Buffers {
  SparseHeight sparse;
  DenseHeight dense;
  cv::Mat gradient, adi;
  std::vector<double> best;              // per-pixel range of the kept point
  std::vector<int> row_start, cols;      // observed pixels per row
  cv::Mat num, den;                      // IDW sums
  cv::Mat zpad, vpad;                    // zero-padded heights / validity for the gradient
  cv::Mat sqrt_b;                        // sqrt(b) before the Gaussian
};

namespace {

void project_into(std::span<const LidarPoint> points, const Eigen::Matrix<double, 3, 4>& M, cv::Size size,
                  const AdiOptions& options, SparseHeight& out, std::vector<double>& best) {
  check_options(options);
  if (size.width <= 0 || size.height <= 0)
    fail(ErrorCategory::InvalidArgument, "ADI: image size {}x{} is empty", size.width, size.height);
  out.z.create(size, CV_32F);
  out.mask.create(size, CV_8U);
  out.z.setTo(0);
  out.mask.setTo(0);
  out.points_in = static_cast<int>(points.size());
  out.dropped_near = out.dropped_behind = out.dropped_outside = out.pixels_observed = 0;
  const int W = size.width, H = size.height;
  best.assign(static_cast<std::size_t>(W) * H, std::numeric_limits<double>::infinity());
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
      if (!mp[idx]) ++out.pixels_observed;
      best[idx] = range;
      zp[idx] = p.z;
      mp[idx] = 1;
    }
  }
}

// Scatter form of the IDW sums: every observed pixel q adds w_pq and w_pq z_q to the pixels of
// its window. With sparse LiDAR (a few % of pixels observed) this costs #observed * 441 per sum
// and, unlike filter2D (which switches to a DFT for a 21x21 kernel), gives an exact Z_p = 0 where
// no neighbour is valid. Rows are split into bands, one per thread; each thread writes only its
// band and visits the observed pixels in the same (row-major) order, so the result does not
// depend on the thread count.
void interpolate_into(const SparseHeight& sparse, const AdiOptions& options, DenseHeight& out,
                      AdiComputer::Buffers& b) {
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

  b.row_start.assign(H + 1, 0);
  b.cols.clear();
  for (int y = 0; y < H; ++y) {
    b.row_start[y] = static_cast<int>(b.cols.size());
    const std::uint8_t* mr = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x)
      if (mr[x]) b.cols.push_back(x);
  }
  b.row_start[H] = static_cast<int>(b.cols.size());

  b.num.create(H, W, CV_32F);
  b.den.create(H, W, CV_32F);
  out.z.create(H, W, CV_32F);
  out.valid.create(H, W, CV_8U);
  // Cost of output row py: the observed pixels whose window reaches it (times the window width)
  // plus the final per-pixel pass.
  std::vector<double> cost(H, 0.0);
  {
    std::vector<double> obs(H + 1, 0.0);  // prefix sums of observed pixels per row
    for (int y = 0; y < H; ++y) obs[y + 1] = obs[y] + (b.row_start[y + 1] - b.row_start[y]);
    for (int y = 0; y < H; ++y)
      cost[y] = (obs[std::min(H, y + R + 1)] - obs[std::max(0, y - R)]) * K + 0.05 * W;
  }
  detail::parallel_weighted(cost, detail::resolve_threads(options.num_threads), [&](int r0, int r1) {
    b.num.rowRange(r0, r1).setTo(0);
    b.den.rowRange(r0, r1).setTo(0);
    for (int qy = std::max(0, r0 - R); qy < std::min(H, r1 + R); ++qy) {
      const float* zr = z.ptr<float>(qy);
      const int y0 = std::max(r0, qy - R), y1 = std::min(r1 - 1, qy + R);
      for (int i = b.row_start[qy]; i < b.row_start[qy + 1]; ++i) {
        const int qx = b.cols[i];
        const float zq = zr[qx];
        const int x0 = std::max(0, qx - R), x1 = std::min(W - 1, qx + R);
        for (int py = y0; py <= y1; ++py) {
          const float* wr = &w[(py - qy + R) * K + (x0 - qx + R)];
          float* nr = b.num.ptr<float>(py) + x0;
          float* dr = b.den.ptr<float>(py) + x0;
          const int n = x1 - x0 + 1;
          for (int j = 0; j < n; ++j) {
            dr[j] += wr[j];
            nr[j] += wr[j] * zq;
          }
        }
      }
    }
    for (int y = r0; y < r1; ++y) {
      const float* zr = z.ptr<float>(y);
      const std::uint8_t* mr = m.ptr<std::uint8_t>(y);
      const float* nr = b.num.ptr<float>(y);
      const float* dr = b.den.ptr<float>(y);
      float* oz = out.z.ptr<float>(y);
      std::uint8_t* ov = out.valid.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        if (mr[x]) {
          oz[x] = zr[x];
          ov[x] = 1;
        } else if (dr[x] > 0) {
          oz[x] = nr[x] / dr[x];
          ov[x] = 1;
        } else {
          oz[x] = 0;
          ov[x] = 0;
        }
      }
    }
  });
}

// sqrt(gx^2 + gy^2) = |z_q - z_p| * c(dx, dy) with c = sqrt([dx != 0]/dx^2 + [dy != 0]/dy^2), so
// a_p = sum_o v_{p+o} |z_{p+o} - z_p| c(o) / sum_o v_{p+o}. Computed per row on zero-padded
// buffers (outside = invalid), one pass per offset over a contiguous row (vectorisable).
void gradient_into(const DenseHeight& dense, const AdiOptions& options, cv::Mat& a, AdiComputer::Buffers& b) {
  check_options(options);
  const cv::Mat& z = dense.z;
  const cv::Mat& valid = dense.valid;
  if (z.type() != CV_32F || valid.type() != CV_8U || z.size() != valid.size() || z.empty())
    fail(ErrorCategory::InvalidArgument, "ADI gradient: expected CV_32F heights and CV_8U validity of one size");
  const int H = z.rows, W = z.cols, R = options.grad_radius;
  b.zpad.create(H + 2 * R, W + 2 * R, CV_32F);
  b.vpad.create(H + 2 * R, W + 2 * R, CV_32F);
  b.zpad.setTo(0);
  b.vpad.setTo(0);
  for (int y = 0; y < H; ++y) {
    const float* zr = z.ptr<float>(y);
    const std::uint8_t* vr = valid.ptr<std::uint8_t>(y);
    float* zo = b.zpad.ptr<float>(y + R) + R;
    float* vo = b.vpad.ptr<float>(y + R) + R;
    for (int x = 0; x < W; ++x) {
      zo[x] = vr[x] ? zr[x] : 0.f;
      vo[x] = vr[x] ? 1.f : 0.f;
    }
  }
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
  // Only the span [first, last] of valid pixels of a row needs work (a_p = 0 where m~_p = 0).
  std::vector<int> first(H, W), last(H, -1);
  std::vector<double> cost(H, 1.0);
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* vr = valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x)
      if (vr[x]) {
        first[y] = std::min(first[y], x);
        last[y] = x;
      }
    cost[y] += last[y] >= first[y] ? static_cast<double>(last[y] - first[y] + 1) * offs.size() : 0.0;
  }
  a.create(H, W, CV_32F);
  detail::parallel_weighted(cost, detail::resolve_threads(options.num_threads), [&](int r0, int r1) {
    std::vector<float> sum(W), cnt(W);
    for (int y = r0; y < r1; ++y) {
      float* ar = a.ptr<float>(y);
      std::fill(ar, ar + W, 0.f);
      if (last[y] < first[y]) continue;
      const int x0 = first[y], n = last[y] - first[y] + 1;
      std::fill(sum.begin(), sum.begin() + n, 0.f);
      std::fill(cnt.begin(), cnt.begin() + n, 0.f);
      const float* zc = b.zpad.ptr<float>(y + R) + R + x0;
      for (const Off& o : offs) {
        const float* zq = b.zpad.ptr<float>(y + R + o.dy) + R + o.dx + x0;
        const float* vq = b.vpad.ptr<float>(y + R + o.dy) + R + o.dx + x0;
        const float c = o.c;
        float* __restrict s = sum.data();
        float* __restrict k = cnt.data();
        for (int x = 0; x < n; ++x) {
          s[x] += vq[x] * std::fabs(zq[x] - zc[x]) * c;
          k[x] += vq[x];
        }
      }
      const std::uint8_t* vr = valid.ptr<std::uint8_t>(y) + x0;
      for (int x = 0; x < n; ++x) ar[x0 + x] = vr[x] ? sum[x] / cnt[x] : 0.f;
    }
  });
}

void normalize_into(const cv::Mat& a, const AdiOptions& options, cv::Mat& out, cv::Mat& s) {
  check_options(options);
  if (a.type() != CV_32F || a.empty()) fail(ErrorCategory::InvalidArgument, "ADI normalisation: expected CV_32F map");
  float amin = std::numeric_limits<float>::infinity();
  for (int y = 0; y < a.rows; ++y) {
    const float* r = a.ptr<float>(y);
    for (int x = 0; x < a.cols; ++x)
      if (r[x] > 0 && r[x] < amin) amin = r[x];
  }
  out.create(a.size(), CV_32F);
  if (!std::isfinite(amin)) {  // P empty: all-zero ADI
    out.setTo(0);
    return;
  }
  const float gain = static_cast<float>(options.gain);
  s.create(a.size(), CV_32F);
  for (int y = 0; y < a.rows; ++y) {
    const float* r = a.ptr<float>(y);
    float* o = s.ptr<float>(y);
    for (int x = 0; x < a.cols; ++x) o[x] = r[x] > 0 ? std::sqrt(gain * (r[x] - amin)) : 0.f;
  }
  const int k = 2 * static_cast<int>(std::ceil(3.0 * options.gaussian_sigma)) + 1;
  cv::GaussianBlur(s, out, cv::Size(k, k), options.gaussian_sigma, options.gaussian_sigma, cv::BORDER_REFLECT_101);
  for (int y = 0; y < out.rows; ++y) {
    float* o = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) o[x] = std::clamp(o[x], 0.f, 1.f);
  }
}

}  // namespace

SparseHeight project_to_sparse_height(std::span<const LidarPoint> points, const Eigen::Matrix<double, 3, 4>& M,
                                      cv::Size size, const AdiOptions& options) {
  SparseHeight out;
  std::vector<double> best;
  project_into(points, M, size, options, out, best);
  return out;
}

DenseHeight interpolate_heights(const SparseHeight& sparse, const AdiOptions& options) {
  AdiComputer::Buffers b;
  DenseHeight out;
  interpolate_into(sparse, options, out, b);
  return out;
}

cv::Mat altitude_gradient(const DenseHeight& dense, const AdiOptions& options) {
  AdiComputer::Buffers b;
  cv::Mat a;
  gradient_into(dense, options, a, b);
  return a;
}

cv::Mat normalize_gradient(const cv::Mat& a, const AdiOptions& options) {
  cv::Mat out, s;
  normalize_into(a, options, out, s);
  return out;
}

AdiComputer::AdiComputer(AdiOptions options) : options_(options), b_(std::make_unique<Buffers>()) {
  check_options(options_);
}
AdiComputer::~AdiComputer() = default;
AdiComputer::AdiComputer(AdiComputer&&) noexcept = default;
AdiComputer& AdiComputer::operator=(AdiComputer&&) noexcept = default;

const cv::Mat& AdiComputer::compute(std::span<const LidarPoint> points, const Eigen::Matrix<double, 3, 4>& velo_to_image,
                                    cv::Size image_size) {
  project_into(points, velo_to_image, image_size, options_, b_->sparse, b_->best);
  interpolate_into(b_->sparse, options_, b_->dense, *b_);
  gradient_into(b_->dense, options_, b_->gradient, *b_);
  normalize_into(b_->gradient, options_, b_->adi, b_->sqrt_b);
  return b_->adi;
}

const cv::Mat& AdiComputer::compute(std::span<const LidarPoint> points, const KittiCalib& calib, cv::Size image_size) {
  return compute(points, calib.velo_to_image(), image_size);
}

const SparseHeight& AdiComputer::sparse() const { return b_->sparse; }
const DenseHeight& AdiComputer::dense() const { return b_->dense; }
const cv::Mat& AdiComputer::gradient() const { return b_->gradient; }

cv::Mat compute_adi(std::span<const LidarPoint> points, const KittiCalib& calib, cv::Size image_size,
                    const AdiOptions& options) {
  AdiComputer c(options);
  return c.compute(points, calib, image_size);  // the header keeps the buffer alive after c is gone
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
