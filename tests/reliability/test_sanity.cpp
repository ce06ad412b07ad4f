// Physical sanity of a frame (vilrt segment's load path, vilrt::load_frame): real KITTI / ORFD frames
// from the shared data, copied into a scratch directory and mutated there. Each impossible frame is
// refused with a message naming the file and the fault; the unmodified frames still load.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "vilrt/api/frame_io.h"
#include "vilrt/error.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/path.h"

namespace vilrt {
namespace {

namespace fs = std::filesystem;
const fs::path kData = VILRT_DATA_DIR;
const fs::path kKo = kData / "kitti_object";

fs::path scratch(const std::string& name) {
  auto d = fs::path(VILRT_BINARY_DIR) / "tests" / "reliability_scratch" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(i), std::istreambuf_iterator<char>()};
}
void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

// `text` with the values of `key` replaced by `values`.
std::string replace_key(const std::string& text, const std::string& key, const std::string& values) {
  return std::regex_replace(text, std::regex("(^|\n)" + key + ":[^\n]*"), "$1" + key + ": " + values);
}

FrameFiles kitti_object_frame() {
  FrameFiles f;
  f.rgb = kKo / "image_2/000000.png";
  f.lidar = kKo / "velodyne/000000.bin";
  f.calib = kKo / "calib/000000.txt";
  return f;
}

void expect_refused(const FrameFiles& f, ErrorCategory cat, std::initializer_list<std::string> parts) {
  try {
    (void)load_frame(f);
    ADD_FAILURE() << "expected the frame to be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), cat) << e.what();
    for (const auto& s : parts) EXPECT_NE(e.message().find(s), std::string::npos) << "'" << s << "' not in: " << e.what();
  }
}

TEST(FrameSanity, RealFramesLoad) {
  const auto k = load_frame(kitti_object_frame());
  EXPECT_GT(k.points.size(), 1000u);
  FrameFiles o;
  o.rgb = kData / "orfd/y0613_1242/image_data/1623721491895.png";
  o.depth = kData / "orfd/y0613_1242/dense_depth/1623721491895.png";
  o.depth_format = DepthFormat::OrfdDense;
  o.calib = kData / "orfd/y0613_1242/calib/1623721491895.txt";
  EXPECT_NO_THROW((void)load_frame(o));
  FrameFiles r;
  r.rgb = kData / "kitti_road/image_2/um_000000.png";
  r.calib = kData / "kitti_road/calib/um_000000.txt";
  r.empty_geometry = true;
  EXPECT_NO_THROW((void)load_frame(r));
}

TEST(FrameSanity, ImageSizeNotMatchingTheCalibIsRefused) {
  // the KITTI frame halved (612x185 from 1224x370): the calib's principal point (604, 180) lies at
  // the image's right / bottom edge
  const auto d = scratch("half_image");
  const cv::Mat img = cv::imread((kKo / "image_2/000000.png").string(), cv::IMREAD_COLOR);
  cv::Mat half;
  cv::resize(img, half, cv::Size(img.cols / 2, img.rows / 2), 0, 0, cv::INTER_AREA);
  const auto p = d / "half.png";
  ASSERT_TRUE(cv::imwrite(p.string(), half));
  auto f = kitti_object_frame();
  f.rgb = p;
  expect_refused(f, ErrorCategory::InvalidArgument,
                 {p.string(), fmt::format("{}x{}", half.cols, half.rows), f.calib.string(), "principal point", "does not match"});
  // the ORFD calib (cx 625, cy 376, a 1280x720 camera) with a KITTI image of 1224x370
  FrameFiles o;
  o.rgb = kKo / "image_2/000000.png";
  o.calib = kData / "orfd/y0613_1242/calib/1623721491895.txt";
  o.empty_geometry = true;
  expect_refused(o, ErrorCategory::InvalidArgument, {o.rgb.string(), o.calib.string(), "does not match"});
}

TEST(FrameSanity, DegenerateExtrinsicsAreRefused) {
  const auto d = scratch("bad_extrinsic");
  const std::string calib = read(kKo / "calib/000000.txt");
  struct Case { const char* key; std::string values; const char* what; };
  const std::string zeros12 = "0 0 0 0 0 0 0 0 0 0 0 0";
  const Case cases[] = {
      {"Tr_velo_to_cam", zeros12, "Tr_velo_to_cam"},
      {"Tr_velo_to_cam", "1 0 0 0 1 0 0 0 1 0 0 0", "Tr_velo_to_cam"},           // rank 1 (rows alike)
      {"Tr_velo_to_cam", "2 0 0 0 0 2 0 0 0 0 2 0", "Tr_velo_to_cam"},           // scaled by 2
      {"Tr_velo_to_cam", "-1 0 0 0 0 -1 0 0 0 0 -1 0", "Tr_velo_to_cam"},        // a reflection (det -1)
      {"R0_rect", "0 0 0 0 0 0 0 0 0", "R0_rect"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const auto p = d / fmt::format("calib_{}.txt", i++);
    write(p, replace_key(calib, c.key, c.values));
    auto f = kitti_object_frame();
    f.calib = p;
    expect_refused(f, ErrorCategory::Io, {p.string(), c.what, "not a rotation"});
  }
  // P2 of zeros: the focal-length message names the calib file
  const auto p = d / "calib_p2.txt";
  write(p, replace_key(calib, "P2", zeros12));
  auto f = kitti_object_frame();
  f.calib = p;
  expect_refused(f, ErrorCategory::Io, {p.string(), "P2", "focal lengths must be > 0"});
  // ORFD: a zero lidar_R
  const auto o = d / "orfd.txt";
  write(o, replace_key(read(kData / "orfd/y0613_1242/calib/1623721491895.txt"), "lidar_R", "0 0 0 0 0 0 0 0 0"));
  try {
    (void)pipeline::read_orfd_calib(o);
    ADD_FAILURE() << "zero lidar_R accepted";
  } catch (const Error& e) {
    EXPECT_NE(e.message().find(o.string()), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("lidar_R"), std::string::npos) << e.what();
  }
}

TEST(FrameSanity, EmptyScanIsRefused) {
  const auto d = scratch("empty_scan");
  const auto p = d / "empty.bin";
  write(p, "");
  auto f = kitti_object_frame();
  f.lidar = p;
  expect_refused(f, ErrorCategory::Io, {p.string(), "empty", "0 points"});
}

TEST(FrameSanity, NonFinitePursuitOptionsAreRefused) {
  pipeline::CenterPath path;
  pipeline::CameraIntrinsics k{700, 700, 600, 180};
  for (double speed : {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN(), -1.0}) {
    pipeline::PurePursuitOptions o;
    o.speed_mps = speed;
    try {
      (void)pipeline::pure_pursuit(path, k, o);
      ADD_FAILURE() << "speed " << speed << " accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.category(), ErrorCategory::InvalidArgument) << e.what();
      EXPECT_NE(e.message().find("speed_mps"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace vilrt
