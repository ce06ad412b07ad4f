#include <cmath>

#include <gtest/gtest.h>

#include "test_util.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/lidar.h"

using namespace vilrt::pipeline;
using vilrt::pipeline::test::data;

TEST(PipelineCalib, ReadsKittiObjectCalib) {
  KittiCalib c = read_kitti_calib(data("kitti_object/calib/000001.txt"));
  // Values as written in the file (P2 row 0, R0_rect, Tr_velo_to_cam).
  EXPECT_DOUBLE_EQ(c.P2(0, 0), 7.215377e+02);
  EXPECT_DOUBLE_EQ(c.P2(0, 3), 4.485728e+01);
  EXPECT_DOUBLE_EQ(c.P2(2, 3), 2.745884e-03);
  EXPECT_DOUBLE_EQ(c.R0_rect(0, 1), 9.837760e-03);
  EXPECT_DOUBLE_EQ(c.Tr_velo_to_cam(2, 3), -2.717806e-01);
  CameraIntrinsics k = CameraIntrinsics::from_kitti(c);
  EXPECT_DOUBLE_EQ(k.fx, 721.5377);
  EXPECT_DOUBLE_EQ(k.cy, 172.854);
}

TEST(PipelineCalib, VeloToImageIsTheProductOfTheThreeMatrices) {
  KittiCalib c = read_kitti_calib(data("kitti_road/calib/um_000000.txt"));
  auto M = c.velo_to_image();
  // Point 10 m ahead on the Velodyne x axis, projected step by step by hand-written loops.
  const double X[4] = {10, 1, -1, 1};
  double cam[3] = {0, 0, 0}, rect[3] = {0, 0, 0}, img[3] = {0, 0, 0};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) cam[r] += c.Tr_velo_to_cam(r, k) * X[k];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) rect[r] += c.R0_rect(r, k) * cam[k];
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) img[r] += c.P2(r, k) * rect[k];
    img[r] += c.P2(r, 3);
  }
  for (int r = 0; r < 3; ++r) {
    double v = 0;
    for (int k = 0; k < 4; ++k) v += M(r, k) * X[k];
    EXPECT_NEAR(v, img[r], 1e-9);
  }
  // Straight ahead lands near the principal point; left (y > 0) is left in the image.
  EXPECT_NEAR(img[0] / img[2], 609.6 - 721.5 * 1.0 / 10.0, 15.0);
}

TEST(PipelineCalib, ReadsOrfdCalib) {
  OrfdCalib c = read_orfd_calib(data("orfd/y0613_1242/calib/1623721491895.txt"));
  EXPECT_DOUBLE_EQ(c.cam_K(0, 0), 1487.752825);
  EXPECT_DOUBLE_EQ(c.cam_K(1, 2), 376.483801);
  EXPECT_DOUBLE_EQ(c.cam_RT(3, 3), 1.0);
  EXPECT_DOUBLE_EQ(c.lidar_R(0, 0), -0.996479);
  EXPECT_DOUBLE_EQ(c.lidar_T(2), 0.0);
  CameraIntrinsics k = CameraIntrinsics::from_orfd(c);
  EXPECT_DOUBLE_EQ(k.fy, 1471.063437);
}

TEST(PipelineCalib, ScaledIntrinsicsFollowPixelCentres) {
  CameraIntrinsics k{100, 200, 49.5, 99.5};
  CameraIntrinsics h = k.scaled(0.5, 0.5);
  EXPECT_DOUBLE_EQ(h.fx, 50);
  EXPECT_DOUBLE_EQ(h.fy, 100);
  EXPECT_DOUBLE_EQ(h.cx, 24.5);  // centre of a 100-wide image stays the centre of a 50-wide one
  EXPECT_DOUBLE_EQ(h.cy, 49.5);
}

TEST(PipelineLidar, ReadsRealScans) {
  // Sizes from the data README: 115,384 and 120,268 points.
  auto a = read_kitti_velodyne(data("kitti_object/velodyne/000000.bin"));
  auto b = read_kitti_velodyne(data("kitti_object/velodyne/000001.bin"));
  EXPECT_EQ(a.size(), 115384u);
  EXPECT_EQ(b.size(), 120268u);
  float rmin = 1e9f, rmax = -1e9f;
  for (const auto& p : b) {
    rmin = std::min(rmin, p.reflectance);
    rmax = std::max(rmax, p.reflectance);
  }
  EXPECT_GE(rmin, 0.0f);
  EXPECT_LE(rmax, 1.0f);
}

TEST(PipelineLidar, ParsesLittleEndianFloats) {
  const float raw[8] = {1.5f, -2.0f, 0.25f, 0.5f, 10.f, 20.f, 30.f, 0.f};
  auto pts = parse_kitti_velodyne(std::as_bytes(std::span(raw)), "mem");
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[0].x, 1.5f);
  EXPECT_EQ(pts[0].y, -2.0f);
  EXPECT_EQ(pts[0].z, 0.25f);
  EXPECT_EQ(pts[0].reflectance, 0.5f);
  EXPECT_EQ(pts[1].z, 30.f);
  EXPECT_TRUE(parse_kitti_velodyne({}, "empty").empty());
}
