// ADI stages against a naive, direct-from-equation reference (double precision) and hand cases.
#include <chrono>
#include <cstdio>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/postprocess.h"

using namespace vilrt::pipeline;
using vilrt::pipeline::test::data;

namespace {

// ---------------- naive reference, written from the paper's equations ----------------
struct Grid {
  int W = 0, H = 0;
  std::vector<double> z;
  std::vector<int> m;
  double& Z(int x, int y) { return z[y * W + x]; }
  int& M(int x, int y) { return m[y * W + x]; }
  double Z(int x, int y) const { return z[y * W + x]; }
  int M(int x, int y) const { return m[y * W + x]; }
};

Grid naive_project(const std::vector<LidarPoint>& pts, const Eigen::Matrix<double, 3, 4>& P, int W, int H) {
  Grid g{W, H, std::vector<double>(W * H, 0.0), std::vector<int>(W * H, 0)};
  std::vector<double> best(W * H, 0.0);
  for (const auto& p : pts) {
    if (!(p.x >= 5.0)) continue;
    double X[4] = {p.x, p.y, p.z, 1.0}, h[3];
    for (int r = 0; r < 3; ++r) {
      h[r] = 0;
      for (int k = 0; k < 4; ++k) h[r] += P(r, k) * X[k];
    }
    if (h[2] <= 0) continue;
    double u = std::round(h[0] / h[2]), v = std::round(h[1] / h[2]);
    if (u < 0 || v < 0 || u >= W || v >= H) continue;
    int x = int(u), y = int(v);
    double range = std::sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2]);
    if (!g.M(x, y) || range < best[y * W + x]) {
      g.M(x, y) = 1;
      g.Z(x, y) = p.z;
      best[y * W + x] = range;
    }
  }
  return g;
}

Grid naive_interpolate(const Grid& s) {
  Grid out = s;
  for (int py = 0; py < s.H; ++py)
    for (int px = 0; px < s.W; ++px) {
      if (s.M(px, py)) continue;
      double Z = 0, N = 0;
      for (int qy = py - 10; qy <= py + 10; ++qy)
        for (int qx = px - 10; qx <= px + 10; ++qx) {
          if (qx < 0 || qy < 0 || qx >= s.W || qy >= s.H || !s.M(qx, qy)) continue;
          double w = 1.0 / std::max(std::hypot(qx - px, qy - py), 1.0);
          Z += w;
          N += w * s.Z(qx, qy);
        }
      out.M(px, py) = Z > 0;
      out.Z(px, py) = Z > 0 ? N / Z : 0.0;
    }
  return out;
}

std::vector<double> naive_gradient(const Grid& d) {
  std::vector<double> a(d.W * d.H, 0.0);
  for (int py = 0; py < d.H; ++py)
    for (int px = 0; px < d.W; ++px) {
      if (!d.M(px, py)) continue;
      double sum = 0;
      int n = 0;
      for (int qy = py - 3; qy <= py + 3; ++qy)
        for (int qx = px - 3; qx <= px + 3; ++qx) {
          if (qx < 0 || qy < 0 || qx >= d.W || qy >= d.H || !d.M(qx, qy)) continue;
          double dz = d.Z(qx, qy) - d.Z(px, py);
          double gx = qx != px ? dz / (qx - px) : 0.0;
          double gy = qy != py ? dz / (qy - py) : 0.0;
          sum += std::sqrt(gx * gx + gy * gy);
          ++n;
        }
      a[py * d.W + px] = sum / n;
    }
  return a;
}

int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
  return i;
}

std::vector<double> naive_normalize(const std::vector<double>& a, int W, int H) {
  double amin = 1e300;
  for (double v : a)
    if (v > 0) amin = std::min(amin, v);
  std::vector<double> out(W * H, 0.0);
  if (amin == 1e300) return out;
  std::vector<double> s(W * H);
  for (int i = 0; i < W * H; ++i) s[i] = a[i] > 0 ? std::sqrt(20.0 * (a[i] - amin)) : 0.0;
  double g[13], S = 0;
  for (int i = -6; i <= 6; ++i) S += g[i + 6] = std::exp(-i * i / (2.0 * 2.0 * 2.0));
  for (double& v : g) v /= S;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double acc = 0;
      for (int j = -6; j <= 6; ++j)
        for (int i = -6; i <= 6; ++i) acc += g[j + 6] * g[i + 6] * s[reflect101(y + j, H) * W + reflect101(x + i, W)];
      out[y * W + x] = std::clamp(acc, 0.0, 1.0);
    }
  return out;
}

// Pinhole looking along +x: u = cu + f y / x (y left -> u left is reversed, irrelevant here),
// v = cv - f z / x.
Eigen::Matrix<double, 3, 4> toy_camera(double f, double cu, double cv) {
  Eigen::Matrix<double, 3, 4> M;
  M << cu, f, 0, 0,  //
      cv, 0, -f, 0,  //
      1, 0, 0, 0;
  return M;
}

SparseHeight to_sparse(const Grid& g) {
  SparseHeight s;
  s.z = cv::Mat::zeros(g.H, g.W, CV_32F);
  s.mask = cv::Mat::zeros(g.H, g.W, CV_8U);
  for (int y = 0; y < g.H; ++y)
    for (int x = 0; x < g.W; ++x) {
      s.z.at<float>(y, x) = static_cast<float>(g.Z(x, y));
      s.mask.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(g.M(x, y));
    }
  s.pixels_observed = cv::countNonZero(s.mask);
  return s;
}

Grid from_dense(const DenseHeight& d) {
  Grid g{d.z.cols, d.z.rows, std::vector<double>(d.z.total()), std::vector<int>(d.z.total())};
  for (int y = 0; y < g.H; ++y)
    for (int x = 0; x < g.W; ++x) {
      g.Z(x, y) = d.z.at<float>(y, x);
      g.M(x, y) = d.valid.at<std::uint8_t>(y, x);
    }
  return g;
}

std::vector<double> to_vec(const cv::Mat& m) {
  std::vector<double> v;
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) v.push_back(m.at<float>(y, x));
  return v;
}

Grid random_sparse(int W, int H, double density, std::mt19937& rng) {
  Grid g{W, H, std::vector<double>(W * H, 0.0), std::vector<int>(W * H, 0)};
  std::uniform_real_distribution<double> u01(0, 1), zd(-2, 3);
  for (int i = 0; i < W * H; ++i)
    if (u01(rng) < density) {
      g.m[i] = 1;
      g.z[i] = static_cast<float>(zd(rng));  // representable in float, as the fast path stores
    }
  return g;
}

}  // namespace

// ---------------- projection ----------------
TEST(PipelineAdi, ProjectionMatchesNaiveOnRandomPoints) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> xd(-3, 60), yd(-20, 20), zd(-3, 3);
  std::vector<LidarPoint> pts(5000);
  for (auto& p : pts) p = {xd(rng), yd(rng), zd(rng), 0.f};
  auto M = toy_camera(20.0, 40.0, 15.0);
  SparseHeight s = project_to_sparse_height(pts, M, {80, 30});
  Grid ref = naive_project(pts, M, 80, 30);
  int observed = 0;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 80; ++x) {
      ASSERT_EQ(s.mask.at<std::uint8_t>(y, x), ref.M(x, y)) << x << "," << y;
      ASSERT_EQ(s.z.at<float>(y, x), static_cast<float>(ref.Z(x, y))) << x << "," << y;
      observed += ref.M(x, y);
    }
  EXPECT_GT(observed, 100);
  EXPECT_GT(s.dropped_near, 0);
  EXPECT_GT(s.dropped_outside, 0);
  EXPECT_EQ(s.pixels_observed, observed);
}

TEST(PipelineAdi, ProjectionHandCases) {
  auto M = toy_camera(1.0, 5.0, 5.0);  // u = 5 + y/x, v = 5 - z/x
  // (a) x < 5 m dropped; (b) nearest range kept; (c) equal range: first point kept;
  // (d) rounding half away from zero: u = 5 + 2.5/1... use x = 10, y = 5 -> u = 5.5 -> 6.
  std::vector<LidarPoint> pts = {
      {4.99f, 0, 0, 0},        // dropped (near)
      {20.f, 0, 1.0f, 0},      // pixel (5, 5) (v = 5 - 0.05), range ~20.02
      {10.f, 0, 0.7f, 0},      // pixel (5, 5) (v = 4.93), nearer: kept
      {12.f, 0.5f, 0, 0},      // pixel (5, 5), range sqrt(144.25)
      {10.f, 5.0f, 0.25f, 0},  // u = 5.5 -> 6, v = 4.975 -> 5 ; range sqrt(125.0625)
      {10.f, 5.0f, -0.25f, 0}, // same pixel, same range: the earlier point (z = 0.25) stays
      {10.f, -100.f, 0, 0},    // u = -5 -> outside
  };
  SparseHeight s = project_to_sparse_height(pts, M, {11, 11});
  EXPECT_EQ(s.dropped_near, 1);
  EXPECT_EQ(s.dropped_outside, 1);
  EXPECT_EQ(s.pixels_observed, 2);
  EXPECT_EQ(s.mask.at<std::uint8_t>(5, 5), 1);
  EXPECT_FLOAT_EQ(s.z.at<float>(5, 5), 0.7f);
  EXPECT_EQ(s.mask.at<std::uint8_t>(5, 6), 1);
  EXPECT_FLOAT_EQ(s.z.at<float>(5, 6), 0.25f);
}

TEST(PipelineAdi, ProjectionDropsPointsBehindTheCamera) {
  // A camera looking along -x: every point with x >= 5 is behind it (depth <= 0).
  Eigen::Matrix<double, 3, 4> M;
  M << 0, 1, 0, 5, 0, 0, 1, 5, -1, 0, 0, 0;
  std::vector<LidarPoint> pts = {{6.f, 0, 0, 0}, {50.f, 1, 1, 0}};
  SparseHeight s = project_to_sparse_height(pts, M, {10, 10});
  EXPECT_EQ(s.dropped_behind, 2);
  EXPECT_EQ(s.pixels_observed, 0);
}

// ---------------- interpolation ----------------
TEST(PipelineAdi, InterpolationHandCases) {
  // 1x4 row, observed z = 1 at x = 0 and z = 4 at x = 3.
  //   x = 1: w = 1 (to x0), 1/2 (to x3) -> (1 + 2) / 1.5 = 2
  //   x = 2: w = 1/2, 1                  -> (0.5 + 4) / 1.5 = 3
  SparseHeight s;
  s.z = (cv::Mat_<float>(1, 4) << 1, 0, 0, 4);
  s.mask = (cv::Mat_<std::uint8_t>(1, 4) << 1, 0, 0, 1);
  DenseHeight d = interpolate_heights(s);
  EXPECT_FLOAT_EQ(d.z.at<float>(0, 0), 1);
  EXPECT_NEAR(d.z.at<float>(0, 1), 2.0, 1e-6);
  EXPECT_NEAR(d.z.at<float>(0, 2), 3.0, 1e-6);
  EXPECT_FLOAT_EQ(d.z.at<float>(0, 3), 4);
  for (int x = 0; x < 4; ++x) EXPECT_EQ(d.valid.at<std::uint8_t>(0, x), 1);

  // 1x30 row with one observation at x = 0: pixels up to x = 10 become valid, x >= 11 stay invalid.
  SparseHeight t;
  t.z = cv::Mat::zeros(1, 30, CV_32F);
  t.mask = cv::Mat::zeros(1, 30, CV_8U);
  t.z.at<float>(0, 0) = 2.5f;
  t.mask.at<std::uint8_t>(0, 0) = 1;
  DenseHeight e = interpolate_heights(t);
  for (int x = 0; x <= 10; ++x) {
    EXPECT_EQ(e.valid.at<std::uint8_t>(0, x), 1) << x;
    EXPECT_FLOAT_EQ(e.z.at<float>(0, x), 2.5f) << x;
  }
  for (int x = 11; x < 30; ++x) {
    EXPECT_EQ(e.valid.at<std::uint8_t>(0, x), 0) << x;
    EXPECT_EQ(e.z.at<float>(0, x), 0.f) << x;
  }
}

TEST(PipelineAdi, InterpolationMatchesNaiveOnRandomSparse) {
  std::mt19937 rng(11);
  for (double density : {0.003, 0.03, 0.3}) {
    for (int threads : {1, 3}) {
      Grid g = random_sparse(57, 41, density, rng);
      AdiOptions o;
      o.num_threads = threads;
      DenseHeight d = interpolate_heights(to_sparse(g), o);
      Grid ref = naive_interpolate(g);
      for (int y = 0; y < g.H; ++y)
        for (int x = 0; x < g.W; ++x) {
          ASSERT_EQ(d.valid.at<std::uint8_t>(y, x), ref.M(x, y)) << density << " " << x << "," << y;
          ASSERT_NEAR(d.z.at<float>(y, x), ref.Z(x, y), 2e-5) << density << " " << x << "," << y;
        }
    }
  }
}

// ---------------- gradient ----------------
TEST(PipelineAdi, GradientHandCases) {
  // Row z = [0, 1, 3], all valid.
  //   p = 1: q = 0 -> |(0-1)/(-1)| = 1, q = 2 -> |(3-1)/1| = 2, self 0 -> 3/3 = 1
  //   p = 0: q = 1 -> 1, q = 2 -> 3/2, self 0 -> 2.5/3
  DenseHeight d;
  d.z = (cv::Mat_<float>(1, 3) << 0, 1, 3);
  d.valid = cv::Mat::ones(1, 3, CV_8U);
  cv::Mat a = altitude_gradient(d);
  EXPECT_NEAR(a.at<float>(0, 1), 1.0, 1e-6);
  EXPECT_NEAR(a.at<float>(0, 0), 2.5 / 3, 1e-6);
  EXPECT_NEAR(a.at<float>(0, 2), (3.0 / 2 + 2.0) / 3, 1e-6);

  // 2x2 with z(1,1) = 2: for p = (0,0) the diagonal q has gx = gy = 2 -> sqrt(8); 4 valid pixels.
  // An invalid pixel neither counts nor gets a value.
  DenseHeight e;
  e.z = (cv::Mat_<float>(2, 3) << 0, 0, 9, 0, 2, 9);
  e.valid = (cv::Mat_<std::uint8_t>(2, 3) << 1, 1, 0, 1, 1, 0);
  cv::Mat b = altitude_gradient(e);
  EXPECT_NEAR(b.at<float>(0, 0), std::sqrt(8.0) / 4, 1e-6);
  EXPECT_EQ(b.at<float>(0, 2), 0.f);
  // p = (0,1) (row 0, col 1): q = (1,1) straight below: gy = 2 -> 2; others 0 -> 2/4.
  EXPECT_NEAR(b.at<float>(0, 1), 0.5, 1e-6);
}

TEST(PipelineAdi, GradientMatchesNaiveOnRandomInterpolated) {
  std::mt19937 rng(5);
  for (double density : {0.002, 0.02, 0.2}) {
    Grid g = random_sparse(64, 37, density, rng);
    DenseHeight d = interpolate_heights(to_sparse(g));
    cv::Mat a = altitude_gradient(d);
    std::vector<double> ref = naive_gradient(from_dense(d));
    for (int y = 0; y < g.H; ++y)
      for (int x = 0; x < g.W; ++x)
        ASSERT_NEAR(a.at<float>(y, x), ref[y * g.W + x], 1e-5 * (1 + ref[y * g.W + x])) << x << "," << y;
  }
}

// ---------------- normalisation ----------------
TEST(PipelineAdi, NormalizationHandCases) {
  // No a_p > 0 -> all-zero ADI.
  cv::Mat z = cv::Mat::zeros(20, 30, CV_32F);
  EXPECT_EQ(cv::countNonZero(normalize_gradient(z)), 0);
  // Constant a > 0 -> b = 0 everywhere -> 0.
  cv::Mat c(20, 30, CV_32F, cv::Scalar(0.7));
  EXPECT_EQ(cv::countNonZero(normalize_gradient(c)), 0);
  // a = 1.05 everywhere but a_p = 1 at one pixel: b = 20 * 0.05 = 1 elsewhere, 0 there, so
  // A = 1 far away and A = 1 - g0^2 at the pixel (g0: centre weight of the 1-D sigma-2 kernel).
  cv::Mat a(41, 41, CV_32F, cv::Scalar(1.05));
  a.at<float>(20, 20) = 1.0f;
  cv::Mat A = normalize_gradient(a);
  double S = 0;
  for (int i = -6; i <= 6; ++i) S += std::exp(-i * i / 8.0);
  const double g0 = 1.0 / S;
  EXPECT_NEAR(A.at<float>(20, 20), 1.0 - g0 * g0, 1e-4);
  EXPECT_NEAR(A.at<float>(0, 0), 1.0, 1e-4);
}

TEST(PipelineAdi, NormalizationMatchesNaive) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 0.2f);
  std::bernoulli_distribution zero(0.3);
  cv::Mat a(23, 35, CV_32F);
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) a.at<float>(y, x) = zero(rng) ? 0.f : u(rng);
  cv::Mat A = normalize_gradient(a);
  std::vector<double> ref = naive_normalize(to_vec(a), a.cols, a.rows);
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) ASSERT_NEAR(A.at<float>(y, x), ref[y * a.cols + x], 2e-5) << x << "," << y;
}

// ---------------- whole chain on the real scans ----------------
namespace {
struct RealFrame {
  std::vector<LidarPoint> pts;
  KittiCalib calib;
  cv::Mat rgb;
};
RealFrame load_frame(const std::string& id) {
  RealFrame f;
  f.pts = read_kitti_velodyne(data("kitti_object/velodyne/" + id + ".bin"));
  f.calib = read_kitti_calib(data("kitti_object/calib/" + id + ".txt"));
  f.rgb = read_image_bgr(data("kitti_object/image_2/" + id + ".png"));
  return f;
}
double mean_in(const cv::Mat& m, cv::Rect r) { return cv::mean(m(r & cv::Rect(0, 0, m.cols, m.rows)))[0]; }
}  // namespace

TEST(PipelineAdi, RealScanMatchesNaiveReference) {
  RealFrame f = load_frame("000001");
  const cv::Size size = f.rgb.size();
  ASSERT_EQ(size, cv::Size(1242, 375));
  SparseHeight s = project_to_sparse_height(f.pts, f.calib.velo_to_image(), size);
  Grid sp = naive_project(f.pts, f.calib.velo_to_image(), size.width, size.height);
  int mismatch = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      mismatch += s.mask.at<std::uint8_t>(y, x) != sp.M(x, y) || s.z.at<float>(y, x) != float(sp.Z(x, y));
  EXPECT_EQ(mismatch, 0);
  EXPECT_GT(s.pixels_observed, 10000);

  DenseHeight d = interpolate_heights(s);
  Grid dref = naive_interpolate(sp);
  double zerr = 0;
  int vmis = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      vmis += d.valid.at<std::uint8_t>(y, x) != dref.M(x, y);
      zerr = std::max(zerr, std::fabs(d.z.at<float>(y, x) - dref.Z(x, y)));
    }
  EXPECT_EQ(vmis, 0);
  EXPECT_LT(zerr, 1e-5);

  cv::Mat a = altitude_gradient(d);
  std::vector<double> aref = naive_gradient(dref);
  double aerr = 0;
  for (int i = 0; i < size.area(); ++i) aerr = std::max(aerr, std::fabs(a.ptr<float>()[i] - aref[i]) / (1 + aref[i]));
  EXPECT_LT(aerr, 1e-5);

  // Final ADI: sqrt amplifies tiny differences of a near its minimum, so compare loosely.
  cv::Mat A = normalize_gradient(a);
  std::vector<double> Aref = naive_normalize(aref, size.width, size.height);
  double Aerr = 0, Asum = 0;
  for (int i = 0; i < size.area(); ++i) {
    Aerr = std::max(Aerr, std::fabs(A.ptr<float>()[i] - Aref[i]));
    Asum += std::fabs(A.ptr<float>()[i] - Aref[i]);
  }
  EXPECT_LT(Aerr, 2e-3);
  EXPECT_LT(Asum / size.area(), 1e-5);
}

TEST(PipelineAdi, RealScansLookRight) {
  auto dir = vilrt::pipeline::test::scratch("adi");
  for (const std::string id : {"000000", "000001"}) {
    RealFrame f = load_frame(id);
    AdiComputer comp;
    cv::Mat A = comp.compute(f.pts, f.calib, f.rgb.size()).clone();
    // The regions compared below must be covered by (interpolated) LiDAR, else "dark" is vacuous.
    auto covered = [&](cv::Rect r) { return cv::countNonZero(comp.dense().valid(r)) / double(r.area()); };
    ASSERT_EQ(A.size(), f.rgb.size());
    double mn, mx;
    cv::minMaxLoc(A, &mn, &mx);
    EXPECT_GE(mn, 0.0);
    EXPECT_LE(mx, 1.0);
    write_probability_png(dir / ("adi_" + id + ".png"), A);
    if (id == "000000") {
      // label_2: Pedestrian box (712, 143)-(810, 307). Road: the ego lane just ahead, bottom centre.
      const double ped = mean_in(A, cv::Rect(712, 143, 98, 164));
      const double road = mean_in(A, cv::Rect(480, 300, 200, 60));
      EXPECT_GT(covered(cv::Rect(480, 300, 200, 60)), 0.95);
      EXPECT_GT(covered(cv::Rect(712, 143, 98, 164)), 0.8);
      EXPECT_GT(ped, road + 0.2) << "pedestrian " << ped << " road " << road;
      std::printf("[ ADI %s ] pedestrian %.3f road %.3f\n", id.c_str(), ped, road);
    } else {
      // label_2: Car box (387, 181)-(423, 203); Truck (599, 156)-(629, 189).
      const double car = mean_in(A, cv::Rect(388, 182, 35, 21));
      const double truck = mean_in(A, cv::Rect(600, 157, 29, 32));
      const double road = mean_in(A, cv::Rect(520, 300, 200, 60));
      EXPECT_GT(covered(cv::Rect(520, 300, 200, 60)), 0.95);
      EXPECT_GT(covered(cv::Rect(388, 182, 35, 21)), 0.8);
      EXPECT_GT(car, road + 0.2) << "car " << car << " road " << road;
      EXPECT_GT(truck, road + 0.2) << "truck " << truck << " road " << road;
      std::printf("[ ADI %s ] car %.3f truck %.3f road %.3f\n", id.c_str(), car, truck, road);
    }
  }
}

TEST(PipelineAdi, NoValidPointGivesAllZero) {
  std::vector<LidarPoint> pts = {{1.f, 0, 0, 0}, {2.f, 1, 1, 0}};  // all nearer than 5 m
  KittiCalib c = read_kitti_calib(data("kitti_object/calib/000001.txt"));
  cv::Mat A = compute_adi(pts, c, {100, 50});
  EXPECT_EQ(cv::countNonZero(A), 0);
}

TEST(PipelineAdi, TensorResizesReplicatesAndNormalises) {
  cv::Mat A(4, 6, CV_32F);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) A.at<float>(y, x) = 0.1f * x + 0.05f * y;
  ChannelNormalization n{{0.5f, 0.4f, 0.3f}, {0.2f, 0.25f, 0.5f}};
  PlanarTensor t = adi_to_tensor(A, {6, 4}, n);
  ASSERT_EQ(t.channels, 3);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 6; ++x) EXPECT_NEAR(t.at(c, y, x), (A.at<float>(y, x) - n.mean[c]) / n.stddev[c], 1e-6);
  // Downscale by 2: bilinear at scale 0.5 averages each 2x2 block.
  PlanarTensor h = adi_to_tensor(A, {3, 2}, ChannelNormalization::identity());
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      double avg = (A.at<float>(2 * y, 2 * x) + A.at<float>(2 * y, 2 * x + 1) + A.at<float>(2 * y + 1, 2 * x) +
                    A.at<float>(2 * y + 1, 2 * x + 1)) / 4;
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(h.at(c, y, x), avg, 1e-6);
    }
}

TEST(PipelineAdi, ComputerReusesBuffersAndIgnoresThreadCount) {
  RealFrame a = load_frame("000000"), b = load_frame("000001");
  AdiOptions one;
  one.num_threads = 1;
  const cv::Mat ref_a = compute_adi(a.pts, a.calib, a.rgb.size(), one);
  const cv::Mat ref_b = compute_adi(b.pts, b.calib, b.rgb.size(), one);
  for (int threads : {2, 3}) {
    AdiOptions o;
    o.num_threads = threads;
    AdiComputer c(o);
    // Alternate frames of different sizes: nothing of the previous frame may leak through.
    for (int round = 0; round < 2; ++round) {
      const cv::Mat& A = c.compute(a.pts, a.calib, a.rgb.size());
      EXPECT_EQ(cv::norm(A, ref_a, cv::NORM_INF), 0.0) << threads;
      const cv::Mat& B = c.compute(b.pts, b.calib, b.rgb.size());
      EXPECT_EQ(cv::norm(B, ref_b, cv::NORM_INF), 0.0) << threads;
    }
    EXPECT_EQ(c.sparse().points_in, static_cast<int>(b.pts.size()));
    EXPECT_EQ(c.sparse().pixels_observed, cv::countNonZero(c.sparse().mask));
  }
}
