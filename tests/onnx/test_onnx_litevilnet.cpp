// LiteViLNet exported from PyTorch (models/python/export_onnx.py), imported by the ONNX frontend
// and run on the reference executor, against the logits PyTorch computed for the same inputs.
// Tolerances (FP32): max |diff| <= 1e-4 * max|logit|, mean |diff| <= 1e-6 * max|logit|.
#include <gtest/gtest.h>

#include <cstdlib>

#include <fmt/format.h>

#include "common.h"
#include "vilrt/ir/stats.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"

namespace fs = std::filesystem;
using namespace vilrt;

namespace {

void check_variant(const fs::path& dir, int64_t h, int64_t w, bool keep_bn) {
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
  const auto d = onnx_test::diff(got, want);
  std::printf("%s: max|logit| %.4g, max abs diff %.3g (%.3g x max), mean abs diff %.3g (%.3g x max)\n",
              dir.filename().c_str(), d.max_ref, d.max_abs, d.max_abs / d.max_ref, d.mean_abs, d.mean_abs / d.max_ref);
  EXPECT_GT(d.max_ref, 0.0);
  EXPECT_LE(d.max_abs, 1e-4 * d.max_ref);
  EXPECT_LE(d.mean_abs, 1e-6 * d.max_ref);
}

const fs::path kE2E = fs::path(VILRT_BINARY_DIR) / "onnx_e2e";

}  // namespace

TEST(onnx_litevilnet, Opset13BnFolded) { check_variant(kE2E / "op13_folded", 96, 320, false); }
TEST(onnx_litevilnet, Opset13BnKept) { check_variant(kE2E / "op13_keepbn", 96, 320, true); }
TEST(onnx_litevilnet, Opset17BnFolded) { check_variant(kE2E / "op17_folded", 96, 320, false); }
TEST(onnx_litevilnet, Opset17BnKept) { check_variant(kE2E / "op17_keepbn", 96, 320, true); }

// Full resolution (384x1248), exported at test time. DISABLED_ in the default run; ctest -L slow runs
// it through the `slow_litevilnet_384x1248` test (tests/onnx/CMakeLists.txt).
TEST(slow_litevilnet, DISABLED_FullResolution384x1248Opset17) {
  const fs::path dir = fs::path(VILRT_BINARY_DIR) / "onnx_e2e" / "full_op17_keepbn";
  fs::create_directories(dir);
  const std::string cmd = fmt::format("'{}' '{}/models/python/export_onnx.py' --height 384 --width 1248 --opset 17 "
                                      "--keep-bn -o '{}/model.onnx' --write-io '{}' > '{}/export.log' 2>&1",
                                      VILRT_PYTHON, VILRT_SOURCE_DIR, dir.string(), dir.string(), dir.string());
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "export failed: " << cmd;
  check_variant(dir, 384, 1248, true);
}
