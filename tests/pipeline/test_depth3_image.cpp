#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"

using namespace vilrt::pipeline;
using vilrt::pipeline::test::data;

TEST(PipelineDepth3, HandValues) {
  // D (mm):          0    3000   6000   12000  15000
  // D_n:             0    .25    .5     1      1
  // M:               0    1      1      0      0
  // inverse M(1-Dn): 0    .75    .5     0      0
  cv::Mat d = (cv::Mat_<float>(1, 5) << 0, 3000, 6000, 12000, 15000);
  cv::Mat e = encode_depth3(d);
  const float expect[5][3] = {{-1, -1, -1}, {-0.5f, 1, 0.5f}, {0, 1, 0}, {1, -1, -1}, {1, -1, -1}};
  for (int x = 0; x < 5; ++x)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(e.at<cv::Vec3f>(0, x)[c], expect[x][c], 1e-6) << x << " " << c;
  // Non-finite depth counts as no data; negative depth clips to 0 with M = 0.
  cv::Mat n = (cv::Mat_<float>(1, 2) << std::nanf(""), -5.f);
  cv::Mat en = encode_depth3(n);
  for (int x = 0; x < 2; ++x)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(en.at<cv::Vec3f>(0, x)[c], -1.f);
}

TEST(PipelineDepth3, KittiDepthU16IsMillimetres) {
  const auto p = data("kitti_road/testing/depth_u16/um_000000.png");
  cv::Mat raw = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16U);
  cv::Mat d = read_kitti_depth_u16(p);
  ASSERT_EQ(d.size(), cv::Size(1242, 375));
  int inrange = 0;
  for (int y = 0; y < raw.rows; ++y)
    for (int x = 0; x < raw.cols; ++x) {
      const int v = raw.at<std::uint16_t>(y, x);
      ASSERT_EQ(d.at<float>(y, x), static_cast<float>(v));
      inrange += v > 0 && v < 12000;
    }
  // The README: 54% non-zero, median about 10.8 m, so a good share is within 12 m.
  EXPECT_GT(inrange, raw.total() / 10);
  PlanarTensor t = depth3_to_tensor(d, d.size());
  int mask_on = 0;
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x) {
      const double D = raw.at<std::uint16_t>(y, x);
      const double dn = std::min(D, 12000.0) / 12000.0;
      const double m = (D > 0 && D < 12000) ? 1 : 0;
      ASSERT_NEAR(t.at(0, y, x), 2 * dn - 1, 1e-6);
      ASSERT_NEAR(t.at(1, y, x), 2 * m - 1, 1e-6);
      ASSERT_NEAR(t.at(2, y, x), 2 * m * (1 - dn) - 1, 1e-6);
      mask_on += t.at(1, y, x) > 0;
    }
  EXPECT_EQ(mask_on, inrange);
}

TEST(PipelineDepth3, OrfdDenseDepthIsMetresTimes256) {
  const auto p = data("orfd/y0613_1242/dense_depth/1623721491895.png");
  cv::Mat raw = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16U);
  cv::Mat d = read_orfd_dense_depth(p);
  ASSERT_EQ(d.size(), cv::Size(1280, 720));
  for (int y = 0; y < raw.rows; y += 7)
    for (int x = 0; x < raw.cols; x += 5)
      ASSERT_NEAR(d.at<float>(y, x), raw.at<std::uint16_t>(y, x) / 256.0 * 1000.0, 1e-3);
  // Median of the non-zero depth is about 12.5 m per the data README.
  std::vector<float> nz;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x)
      if (d.at<float>(y, x) > 0) nz.push_back(d.at<float>(y, x));
  std::nth_element(nz.begin(), nz.begin() + nz.size() / 2, nz.end());
  EXPECT_NEAR(nz[nz.size() / 2], 12500.0, 1500.0);
}

TEST(PipelineDepth3, TensorUsesNearestResize) {
  // 2x4 depth downscaled to 1x2 by nearest: no blending of "no data" (0) with depth.
  cv::Mat d = (cv::Mat_<float>(2, 4) << 0, 6000, 3000, 0, 6000, 0, 0, 3000);
  PlanarTensor t = depth3_to_tensor(d, {2, 1});
  for (int x = 0; x < 2; ++x) {
    const float m = t.at(1, 0, x);
    EXPECT_TRUE(m == 1.f || m == -1.f) << m;
    // the chosen source pixel is one of the four of its 2x2 block
    const float dn = (t.at(0, 0, x) + 1) / 2 * 12000;
    EXPECT_TRUE(dn == 0 || dn == 6000 || dn == 3000) << dn;
  }
}

TEST(PipelineImage, RgbTensorAtNativeSize) {
  const auto p = data("kitti_road/image_2/um_000000.png");
  cv::Mat bgr = read_image_bgr(p);
  ASSERT_EQ(bgr.size(), cv::Size(1242, 375));
  PlanarTensor t = rgb_to_tensor(bgr, bgr.size());
  const float mean[3] = {0.485f, 0.456f, 0.406f}, sd[3] = {0.229f, 0.224f, 0.225f};
  for (int y = 0; y < bgr.rows; y += 3)
    for (int x = 0; x < bgr.cols; x += 3) {
      const cv::Vec3b px = bgr.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c)  // channel c is R, G, B = BGR index 2 - c
        ASSERT_NEAR(t.at(c, y, x), (px[2 - c] / 255.0 - mean[c]) / sd[c], 1e-5);
    }
}

TEST(PipelineImage, RgbTensorDownscaleAveragesBlocks) {
  cv::Mat bgr = read_image_bgr(data("kitti_road/image_2/um_000001.png"));
  cv::Mat crop = bgr(cv::Rect(0, 0, 1240, 374)).clone();
  PlanarTensor t = rgb_to_tensor(crop, {620, 187}, ChannelNormalization::identity());
  for (int y = 0; y < 187; y += 5)
    for (int x = 0; x < 620; x += 5)
      for (int c = 0; c < 3; ++c) {
        double s = 0;
        for (int j = 0; j < 2; ++j)
          for (int i = 0; i < 2; ++i) s += crop.at<cv::Vec3b>(2 * y + j, 2 * x + i)[2 - c];
        ASSERT_NEAR(t.at(c, y, x), s / 4 / 255.0, 1.0 / 255 + 1e-6);
      }
}
