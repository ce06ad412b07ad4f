// LiteViLNet exported from PyTorch (models/python/export_onnx.py), imported by the ONNX frontend
// and run on the reference executor, against the logits PyTorch computed for the same inputs.
// Tolerances (FP32): max |diff| <= 1e-4 * max|logit|, mean |diff| <= 1e-6 * max|logit|.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include <fmt/format.h>

#include "common.h"
#include "vilrt/ir/stats.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"

namespace fs = std::filesystem;
using namespace vilrt;

namespace {

void check_variant(const fs::path& dir, int64_t h, int64_t w, bool keep_bn, double mean_bound = 1e-6) {
  SCOPED_TRACE(dir.string());
  const ir::Graph g = onnx::import_onnx(dir / "model.onnx");
  const Shape in_shape{1, 3, h, w};
  const Tensor rgb = load_raw_f32(dir / "rgb.f32", in_shape);
  const Tensor geo = load_raw_f32(dir / "geo.f32", in_shape);
  const Tensor want = load_raw_f32(dir / "logits.f32", Shape{1, 1, h, w});

  // The decomposed patterns are recognised: no Erf, no HardSigmoid·x, no ReduceMean chains left.
  const auto hist = ir::op_histogram(g);
  EXPECT_EQ(hist.count("Erf"), 0u);
  EXPECT_EQ(hist.count("Pow"), 0u);
  EXPECT_EQ(hist.count("Sqrt"), 0u);
  EXPECT_EQ(hist.at("LayerNorm"), 5);
  EXPECT_EQ(hist.at("Gelu"), 2);
  EXPECT_EQ(hist.at("HardSwish"), 25);
  EXPECT_EQ(hist.count("BatchNorm") != 0, keep_bn);
  // State-dict names survive: parameters grouped by their first component.
  const auto params = ir::count_params(g);
  EXPECT_GT(params.by_part.count("msfm"), 0u);
  for (const char* part : {"rgb", "geo", "msfm", "bridge", "decoder", "head"}) EXPECT_GT(params.by_part.count(part), 0u) << part;
  for (const auto& kv : params.by_part) EXPECT_EQ(kv.first.find("onnx::"), std::string::npos) << kv.first;
  // The imported weights are the exported initializers: 14,021,096 values folded, 14,075,080 with BN
  // (of which 2 x 17,974 running statistics are buffers, not parameters).
  EXPECT_EQ(params.total, keep_bn ? 14075080 - 2 * 17974 : 14021096);

  const auto out = ref::Executor(g).run({{"rgb", rgb}, {"geo", geo}});
  const Tensor& got = out.at("logits");
  ASSERT_EQ(got.shape, want.shape);
  save_raw_f32(dir / "vilrt_logits.f32", got);  // for offline comparison (e.g. with a float64 PyTorch run)
  const auto d = onnx_test::diff(got, want);
  std::printf("%s: max|logit| %.4g, max abs diff %.3g (%.3g x max), mean abs diff %.3g (%.3g x max)\n",
              dir.filename().c_str(), d.max_ref, d.max_abs, d.max_abs / d.max_ref, d.mean_abs, d.mean_abs / d.max_ref);
  EXPECT_GT(d.max_ref, 0.0);
  EXPECT_LE(d.max_abs, 1e-4 * d.max_ref);
  EXPECT_LE(d.mean_abs, mean_bound * d.max_ref);
}

const fs::path kE2E = fs::path(VILRT_BINARY_DIR) / "onnx_e2e";

}  // namespace

TEST(onnx_litevilnet, Opset13BnFolded) { check_variant(kE2E / "op13_folded", 96, 320, false); }
TEST(onnx_litevilnet, Opset13BnKept) { check_variant(kE2E / "op13_keepbn", 96, 320, true); }
TEST(onnx_litevilnet, Opset17BnFolded) { check_variant(kE2E / "op17_folded", 96, 320, false); }
TEST(onnx_litevilnet, Opset17BnKept) { check_variant(kE2E / "op17_keepbn", 96, 320, true); }

// Full resolution (384x1248), exported at test time. DISABLED_ in the default run; ctest -L slow runs
// it through the `slow_litevilnet_384x1248` test (tests/onnx/CMakeLists.txt).
// At this size PyTorch's own float32 logits are ~1.4e-6 x max|logit| (mean) from PyTorch in float64,
// above the 1e-6 bound, so the bounds are checked against float64 PyTorch and the float32
// comparison has a mean bound of 1e-5 (the max bound stays 1e-4).
TEST(slow_litevilnet, DISABLED_FullResolution384x1248Opset17) {
  const int64_t h = 384, w = 1248;
  const fs::path dir = fs::path(VILRT_BINARY_DIR) / "onnx_e2e" / "full_op17_keepbn";
  fs::create_directories(dir);
  const std::string cmd = fmt::format(
      "'{0}' '{1}/models/python/export_onnx.py' --height {3} --width {4} --opset 17 --keep-bn -o '{2}/model.onnx' "
      "--write-io '{2}' > '{2}/export.log' 2>&1 && '{0}' '{1}/tests/onnx/pytorch_logits_f64.py' '{2}' {3} {4} >> "
      "'{2}/export.log' 2>&1",
      VILRT_PYTHON, VILRT_SOURCE_DIR, dir.string(), h, w);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "export failed: " << cmd;
  check_variant(dir, h, w, true, /*mean_bound_fp32=*/1e-5);

  // Against float64 PyTorch: the bounds.
  const Tensor got = load_raw_f32(dir / "vilrt_logits.f32", Shape{1, 1, h, w});
  std::ifstream f(dir / "logits_f64.bin", std::ios::binary);
  std::vector<double> ref(size_t(h * w));
  f.read(reinterpret_cast<char*>(ref.data()), std::streamsize(ref.size() * sizeof(double)));
  ASSERT_TRUE(f) << "logits_f64.bin is short";
  double mx = 0, max_abs = 0, sum = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    mx = std::max(mx, std::fabs(ref[i]));
    const double e = std::fabs(double(got.data[i]) - ref[i]);
    max_abs = std::max(max_abs, e);
    sum += e;
  }
  const double mean_abs = sum / double(ref.size());
  std::printf("vs float64 PyTorch: max abs diff %.3g (%.3g x max), mean abs diff %.3g (%.3g x max)\n", max_abs,
              max_abs / mx, mean_abs, mean_abs / mx);
  EXPECT_LE(max_abs, 1e-4 * mx);
  EXPECT_LE(mean_abs, 1e-6 * mx);
}
