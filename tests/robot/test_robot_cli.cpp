// `vilrt segment` and `vilrt eval` through the built binary on the real frames: the files written,
// the raw input dumps against the pipeline/ library's functions, bad input surfaced as a non-zero
// exit with a message naming the file and the problem. The plans (96 x 320, FP32 and FP16) come
// from the ctest fixture robot_plans (tests/robot/CMakeLists.txt).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "vilrt/pipeline/adi.h"
#include "vilrt/pipeline/calib.h"
#include "vilrt/pipeline/depth3.h"
#include "vilrt/pipeline/image.h"
#include "vilrt/pipeline/lidar.h"

namespace fs = std::filesystem;
namespace pl = vilrt::pipeline;

namespace {

const fs::path kData = VILRT_DATA_DIR;
const fs::path kObj = kData / "kitti_object";
const fs::path kOrfd = kData / "orfd" / "y0613_1242";
const fs::path kBin = fs::path(VILRT_BINARY_DIR) / "bin" / "vilrt";
const fs::path kPlans = fs::path(VILRT_BINARY_DIR) / "testdata" / "robot" / "plans";
const fs::path kPlan = kPlans / "lv96x320.plan";
const fs::path kPlan16 = kPlans / "lv96x320_fp16.plan";

struct CliRun {
  int rc = -1;
  std::string out;  // stdout + stderr
};

CliRun run(const std::string& args) {
  const std::string cmd = kBin.string() + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::path(VILRT_BINARY_DIR) / "testdata" / "robot" / "cli" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<float> read_f32(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::vector<char> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<float> v(b.size() / 4);
  std::memcpy(v.data(), b.data(), v.size() * 4);
  return v;
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string kitti_args(const std::string& id) {
  return "--rgb " + q(kObj / "image_2" / (id + ".png")) + " --lidar " + q(kObj / "velodyne" / (id + ".bin")) +
         " --calib " + q(kObj / "calib" / (id + ".txt"));
}

// Expects failure with a message that contains every needle.
void expect_error(const std::string& args, const std::vector<std::string>& needles) {
  const CliRun r = run(args);
  EXPECT_NE(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("vilrt: error:"), std::string::npos) << r.out;
  for (const auto& n : needles) EXPECT_NE(r.out.find(n), std::string::npos) << "missing '" << n << "' in:\n" << r.out;
}

}  // namespace

TEST(RobotCli, SegmentKittiScanWritesEveryOutput) {
  ASSERT_TRUE(fs::exists(kPlan)) << "fixture plan missing: " << kPlan;
  const fs::path out = temp_dir("seg_kitti");
  const CliRun r = run("segment --plan " + q(kPlan) + " " + kitti_args("000001") + " -o " + q(out));
  ASSERT_EQ(r.rc, 0) << r.out;
  for (const char* f : {"mask.png", "prob.png", "heatmap.png", "overlay.png", "adi.png", "path.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f << "\n" << r.out;
  const cv::Mat mask = cv::imread((out / "mask.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(mask.size(), cv::Size(1242, 375));
  EXPECT_EQ(mask.type(), CV_8U);
  EXPECT_NE(r.out.find("LiDAR 120268 points"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("latency   preprocess"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| model "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seed"), std::string::npos) << r.out;  // says the weights are seeded
}

TEST(RobotCli, SegmentDumpsAdiAndNetworkInputsExactly) {
  const fs::path out = temp_dir("seg_dump"), dump = out / "inputs";
  const CliRun r = run("segment --plan " + q(kPlan) + " " + kitti_args("000000") + " -o " + q(out) + " --dump-inputs " +
                    q(dump) + " --repeat 2 --warmup 0");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("end to end, 0 warm-up + 2 timed runs"), std::string::npos) << r.out;
  // Independent computation with the one-shot library functions.
  const auto pts = pl::read_kitti_velodyne(kObj / "velodyne" / "000000.bin");
  const auto calib = pl::read_kitti_calib(kObj / "calib" / "000000.txt");
  const cv::Mat bgr = pl::read_image_bgr(kObj / "image_2" / "000000.png");
  const cv::Mat adi = pl::compute_adi(pts, calib, bgr.size());
  const auto adi_dump = read_f32(dump / "adi.f32");
  ASSERT_EQ(adi_dump.size(), size_t(1224) * 370);
  float lo = 1, hi = 0;
  for (size_t i = 0; i < adi_dump.size(); ++i) {
    lo = std::min(lo, adi_dump[i]);
    hi = std::max(hi, adi_dump[i]);
    ASSERT_EQ(adi_dump[i], adi.ptr<float>()[i]) << "pixel " << i;
  }
  EXPECT_GE(lo, 0.f);
  EXPECT_LE(hi, 1.f);
  EXPECT_GT(hi, 0.f);
  EXPECT_EQ(read_f32(dump / "rgb.f32"), pl::rgb_to_tensor(bgr, {320, 96}).data);
  EXPECT_EQ(read_f32(dump / "geo.f32"), pl::adi_to_tensor(adi, {320, 96}).data);
}

TEST(RobotCli, SegmentOrfdDenseDepth) {
  const fs::path out = temp_dir("seg_orfd"), dump = out / "inputs";
  const std::string ts = "1623721492290";
  const CliRun r = run("segment --plan " + q(kPlan) + " --rgb " + q(kOrfd / "image_data" / (ts + ".png")) + " --depth " +
                    q(kOrfd / "dense_depth" / (ts + ".png")) + " --depth-format orfd --calib " +
                    q(kOrfd / "calib" / (ts + ".txt")) + " --camera-height 1.2 -o " + q(out) + " --dump-inputs " + q(dump));
  ASSERT_EQ(r.rc, 0) << r.out;
  for (const char* f : {"mask.png", "heatmap.png", "overlay.png", "depth3.png", "path.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_EQ(cv::imread((out / "overlay.png").string()).size(), cv::Size(1280, 720));
  const cv::Mat d = pl::read_orfd_dense_depth(kOrfd / "dense_depth" / (ts + ".png"));
  const cv::Mat e = pl::encode_depth3(d);
  const auto dump3 = read_f32(dump / "depth3.f32");
  ASSERT_EQ(dump3.size(), size_t(3) * 1280 * 720);
  const size_t plane = size_t(1280) * 720;
  for (int c = 0; c < 3; ++c)
    for (size_t i = 0; i < plane; i += 997) ASSERT_EQ(dump3[c * plane + i], e.at<cv::Vec3f>(int(i / 1280), int(i % 1280))[c]);
  EXPECT_EQ(read_f32(dump / "geo.f32"), pl::depth3_to_tensor(d, {320, 96}).data);
}

TEST(RobotCli, SegmentKittiDepthU16) {
  const fs::path out = temp_dir("seg_depth_u16");
  const fs::path t = kData / "kitti_road" / "testing";
  const CliRun r = run("segment --plan " + q(kPlan) + " --rgb " + q(t / "image_2" / "um_000000.png") + " --depth " +
                    q(t / "depth_u16" / "um_000000.png") + " --calib " + q(t / "calib" / "um_000000.txt") + " -o " + q(out));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(fs::exists(out / "depth3.png"));
  EXPECT_NE(r.out.find("depth (kitti)"), std::string::npos) << r.out;
}

TEST(RobotCli, BadInputIsAClearErrorNamingTheFile) {
  const fs::path d = temp_dir("bad");
  const std::string plan = "segment --plan " + q(kPlan) + " -o " + q(d / "out");
  const std::string img = q(kObj / "image_2" / "000001.png"), bin = q(kObj / "velodyne" / "000001.bin"),
                    calib = q(kObj / "calib" / "000001.txt");
  // Missing and corrupt images.
  expect_error(plan + " --rgb " + q(d / "none.png") + " --lidar " + bin + " --calib " + calib,
               {(d / "none.png").string(), "does not exist"});
  { std::ofstream(d / "corrupt.png") << "this is not a PNG at all"; }
  expect_error(plan + " --rgb " + q(d / "corrupt.png") + " --lidar " + bin + " --calib " + calib,
               {(d / "corrupt.png").string(), "not a decodable image"});
  // A .bin of 20 bytes; a .bin with a NaN point.
  { std::ofstream(d / "short.bin", std::ios::binary) << std::string(20, '\0'); }
  expect_error(plan + " --rgb " + img + " --lidar " + q(d / "short.bin") + " --calib " + calib,
               {(d / "short.bin").string(), "not a multiple of 16"});
  {
    const float pts[8] = {10, 1, -1, 0.5f, 12, NAN, -1, 0.5f};
    std::ofstream(d / "nan.bin", std::ios::binary).write(reinterpret_cast<const char*>(pts), sizeof pts);
  }
  expect_error(plan + " --rgb " + img + " --lidar " + q(d / "nan.bin") + " --calib " + calib,
               {(d / "nan.bin").string(), "point 1", "non-finite"});
  // Calib without Tr_velo_to_cam; calib with a non-numeric value.
  std::ifstream in(kObj / "calib" / "000001.txt");
  std::string line, no_tr, bad_num;
  while (std::getline(in, line)) {
    if (line.rfind("Tr_velo_to_cam", 0) != 0) no_tr += line + "\n";
    bad_num += (line.rfind("R0_rect", 0) == 0 ? "R0_rect: 1 0 zero 0 1 0 0 0 1" : line) + "\n";
  }
  { std::ofstream(d / "no_tr.txt") << no_tr; }
  { std::ofstream(d / "bad_num.txt") << bad_num; }
  expect_error(plan + " --rgb " + img + " --lidar " + bin + " --calib " + q(d / "no_tr.txt"),
               {(d / "no_tr.txt").string(), "missing key 'Tr_velo_to_cam'"});
  expect_error(plan + " --rgb " + img + " --lidar " + bin + " --calib " + q(d / "bad_num.txt"),
               {(d / "bad_num.txt").string(), "non-numeric value 'zero'"});
  // An 8-bit depth PNG.
  cv::imwrite((d / "depth8.png").string(), cv::Mat(375, 1242, CV_8U, cv::Scalar(7)));
  expect_error(plan + " --rgb " + img + " --depth " + q(d / "depth8.png"),
               {(d / "depth8.png").string(), "expected a 16-bit single-channel PNG, got 8-bit"});
  // LiDAR without calib; neither geometry; a file that is not a plan.
  expect_error(plan + " --rgb " + img + " --lidar " + bin, {"000001.bin", "needs --calib"});
  expect_error(plan + " --rgb " + img, {"either --lidar"});
  expect_error("segment --plan " + q(d / "corrupt.png") + " -o " + q(d / "out") + " --rgb " + img + " --lidar " + bin +
                   " --calib " + calib,
               {(d / "corrupt.png").string()});
}

TEST(RobotCli, EvalKittiRoadSmokeOnTheRealGroundTruth) {
  // The only real frames with road ground truth (KITTI road training) have no LiDAR or depth: the
  // run uses empty geometry and the built-in seeded weights, so the numbers check the path only.
  const CliRun r = run("eval --plan " + q(kPlan) + " --dataset " + q(kData / "kitti_road") +
                    " --protocol kitti --allow-missing-geometry");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("2 frame(s)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("MaxF "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("AP "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("meaningless"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[2/2] um_000001"), std::string::npos) << r.out;  // progress, not a TTY
  // Without the flag: refused, saying why.
  const CliRun n = run("eval --plan " + q(kPlan) + " --dataset " + q(kData / "kitti_road") + " --protocol kitti");
  EXPECT_NE(n.rc, 0);
  EXPECT_NE(n.out.find("no geometry"), std::string::npos) << n.out;
}

TEST(RobotCli, EvalOrfdWithoutGroundTruthSaysSo) {
  const CliRun r = run("eval --plan " + q(kPlan) + " --dataset " + q(kOrfd) + " --protocol orfd");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("no ground truth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("_fillcolor.png"), std::string::npos) << r.out;
}

TEST(RobotCli, EvalCompareFp16AgainstFp32OnOrfd) {
  ASSERT_TRUE(fs::exists(kPlan16));
  const CliRun r = run("eval --compare " + q(kPlan) + " " + q(kPlan16) + " --dataset " + q(kOrfd) + " --protocol orfd");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("agreement over 6 frame(s), 184320 pixels"), std::string::npos) << r.out;
  // FP16 storage vs FP32 on seeded weights: decisions agree almost everywhere.
  const size_t at = r.out.find("agree on ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GT(std::stod(r.out.substr(at + 9)), 99.0) << r.out;
}
