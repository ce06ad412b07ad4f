// Every bad input is a vilrt::Error naming the file and the problem (no crash).
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/ground_truth.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/lidar.h"
#include "vilrt/pipeline/path.h"
#include "vilrt/pipeline/postprocess.h"

using namespace vilrt::pipeline;
using vilrt::ErrorCategory;
using vilrt::pipeline::test::expect_error;
using vilrt::pipeline::test::scratch;
using vilrt::pipeline::test::write_bytes;

TEST(PipelineBadInput, MissingAndCorruptImages) {
  auto dir = scratch("bad_images");
  const auto missing = dir / "nope.png";
  expect_error([&] { read_image_bgr(missing); }, ErrorCategory::Io, {missing.string(), "does not exist"});
  const auto corrupt = dir / "corrupt.png";
  write_bytes(corrupt, std::string("\x89PNG\r\n\x1a\n") + "garbage that is not a png");
  expect_error([&] { read_image_bgr(corrupt); }, ErrorCategory::Io, {corrupt.string(), "not a decodable image"});
  // A truncated copy of a real frame.
  std::ifstream in(vilrt::pipeline::test::data("kitti_road/image_2/um_000000.png"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto truncated = dir / "truncated.png";
  write_bytes(truncated, bytes.substr(0, 100));
  expect_error([&] { read_image_bgr(truncated); }, ErrorCategory::Io, {truncated.string()});
  expect_error([&] { read_kitti_road_gt(corrupt); }, ErrorCategory::Io, {corrupt.string()});
  expect_error([&] { read_image_bgr(dir); }, ErrorCategory::Io, {"not a regular file"});
}

TEST(PipelineBadInput, VelodyneSizeNotMultipleOf16) {
  auto dir = scratch("bad_bin");
  const auto p = dir / "short.bin";
  write_bytes(p, std::string(16 * 3 + 5, '\0'));
  expect_error([&] { read_kitti_velodyne(p); }, ErrorCategory::Io, {p.string(), "53 bytes", "multiple of 16"});
  expect_error([&] { read_kitti_velodyne(dir / "missing.bin"); }, ErrorCategory::Io, {"missing.bin", "does not exist"});
}

TEST(PipelineBadInput, VelodyneNaNPoint) {
  auto dir = scratch("nan_bin");
  float pts[12] = {10, 0, 0, 0, 11, 1, 1, 0, 12, std::nanf(""), 0, 0};
  const auto p = dir / "nan.bin";
  write_bytes(p, std::string(reinterpret_cast<const char*>(pts), sizeof(pts)));
  expect_error([&] { read_kitti_velodyne(p); }, ErrorCategory::Io, {p.string(), "point 2", "non-finite"});
  // Points built in memory get the same check in the projection.
  std::vector<LidarPoint> v = {{10, 0, 0, 0}, {INFINITY, 0, 0, 0}};
  KittiCalib c = read_kitti_calib(vilrt::pipeline::test::data("kitti_object/calib/000001.txt"));
  expect_error([&] { compute_adi(v, c, {50, 20}); }, ErrorCategory::InvalidArgument, {"point 1", "non-finite"});
}

TEST(PipelineBadInput, CalibMissingKeyOrNonNumeric) {
  auto dir = scratch("bad_calib");
  const std::string p2 = "P2: 7.2e+02 0 6.0e+02 4.4e+01 0 7.2e+02 1.7e+02 0.2 0 0 1 0.002\n";
  const std::string r0 = "R0_rect: 1 0 0 0 1 0 0 0 1\n";
  const std::string tr = "Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0\n";
  const auto missing = dir / "missing.txt";
  write_bytes(missing, p2 + r0);
  expect_error([&] { read_kitti_calib(missing); }, ErrorCategory::Io, {missing.string(), "missing key 'Tr_velo_to_cam'"});
  const auto nonnum = dir / "nonnum.txt";
  write_bytes(nonnum, p2 + "R0_rect: 1 0 0 0 abc 0 0 0 1\n" + tr);
  expect_error([&] { read_kitti_calib(nonnum); }, ErrorCategory::Io, {nonnum.string(), "line 2", "R0_rect", "'abc'"});
  const auto count = dir / "count.txt";
  write_bytes(count, p2 + "R0_rect: 1 0 0 0 1 0 0 0\n" + tr);
  expect_error([&] { read_kitti_calib(count); }, ErrorCategory::Io, {count.string(), "R0_rect", "8 values, expected 9"});
  const auto nocolon = dir / "nocolon.txt";
  write_bytes(nocolon, p2 + "garbage line\n");
  expect_error([&] { read_kitti_calib(nocolon); }, ErrorCategory::Io, {nocolon.string(), "line 2"});
  const auto orfd = dir / "orfd.txt";
  write_bytes(orfd, "cam_K: 1 0 0 0 1 0 0 0 1\n");
  expect_error([&] { read_orfd_calib(orfd); }, ErrorCategory::Io, {orfd.string(), "missing key 'cam_RT'"});
  expect_error([&] { read_kitti_calib(dir / "nope.txt"); }, ErrorCategory::Io, {"nope.txt", "does not exist"});
  // A good file built from the same lines parses.
  const auto good = dir / "good.txt";
  write_bytes(good, p2 + r0 + tr);
  EXPECT_DOUBLE_EQ(read_kitti_calib(good).P2(0, 3), 44.0);
}

TEST(PipelineBadInput, DepthPngNot16Bit) {
  auto dir = scratch("bad_depth");
  const auto p8 = dir / "depth8.png";
  cv::imwrite(p8.string(), cv::Mat(4, 4, CV_8U, cv::Scalar(7)));
  expect_error([&] { read_kitti_depth_u16(p8); }, ErrorCategory::Io, {p8.string(), "16-bit", "8-bit"});
  expect_error([&] { read_orfd_dense_depth(p8); }, ErrorCategory::Io, {p8.string(), "16-bit"});
  const auto p3 = dir / "depth16x3.png";
  cv::imwrite(p3.string(), cv::Mat(4, 4, CV_16UC3, cv::Scalar(7, 7, 7)));
  expect_error([&] { read_kitti_depth_u16(p3); }, ErrorCategory::Io, {p3.string(), "3 channel"});
  expect_error([&] { read_orfd_dense_depth(dir / "none.png"); }, ErrorCategory::Io, {"none.png", "does not exist"});
  expect_error([&] { encode_depth3(cv::Mat(2, 2, CV_8U)); }, ErrorCategory::InvalidArgument, {"depth"});
}

TEST(PipelineBadInput, WrongSizesAndOptions) {
  expect_error([] { sigmoid_probabilities(std::vector<float>(5), 2, 3); }, ErrorCategory::InvalidArgument, {"5 logits"});
  expect_error([] { overlay_mask(cv::Mat(2, 2, CV_8UC3), cv::Mat(3, 3, CV_8U)); }, ErrorCategory::InvalidArgument,
               {"does not match"});
  PathOptions even;
  even.smooth_window = 4;
  expect_error([&] { extract_center_path(cv::Mat::zeros(3, 3, CV_8U), even); }, ErrorCategory::InvalidArgument,
               {"smooth_window"});
  AdiOptions bad;
  bad.gaussian_sigma = 0;
  expect_error([&] { project_to_sparse_height({}, Eigen::Matrix<double, 3, 4>::Zero(), {4, 4}, bad); },
               ErrorCategory::InvalidArgument, {"gaussian_sigma"});
  auto dir = scratch("bad_write");
  const auto out = dir / "no_such_dir" / "x.png";
  expect_error([&] { write_png(out, cv::Mat(2, 2, CV_8U, cv::Scalar(1))); }, ErrorCategory::Io, {out.string()});
}
