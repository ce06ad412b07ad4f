// PyTorch-exported LiteViLNet (models/python/export_onnx.py, 96x320) imported by the ONNX frontend
// and compiled: the FP32 plan (plain plan executor) matches the reference executor on the imported
// graph (1e-5 relative) and PyTorch's logits (1e-4 of max |logit|, the importer's tolerance).
#include <filesystem>

#include "test_util.h"
#include "vilrt/onnx/importer.h"

namespace vilrt::testing {
namespace {

namespace fs = std::filesystem;
using namespace vilrt::compiler;

void check(const std::string& variant, bool keep_bn) {
  SCOPED_TRACE(variant);
  const fs::path dir = fs::path(VILRT_BINARY_DIR) / "compiler_onnx" / variant;
  const ir::Graph g = onnx::import_onnx(dir / "model.onnx");
  const Shape s{1, 3, 96, 320};
  const std::map<std::string, Tensor> in{{"rgb", load_raw_f32(dir / "rgb.f32", s)}, {"geo", load_raw_f32(dir / "geo.f32", s)}};
  const Tensor torch_logits = load_raw_f32(dir / "logits.f32", Shape{1, 1, 96, 320});
  const auto r = compile(g);
  EXPECT_EQ(r.summary.ops_after.count("BatchNorm"), 0u);
  if (keep_bn) EXPECT_GT(r.summary.ops_before.at("BatchNorm"), 0);
  EXPECT_EQ(r.summary.ops_after.count("Softmax"), 0u);
  EXPECT_EQ(r.summary.ops_after.at("GlobalQueryAttention"), 5);
  EXPECT_GE(double(r.summary.no_reuse_bytes), 3.0 * double(r.summary.arena_bytes));
  const auto want = ref::Executor(g).run(in).at("logits");
  const auto got = plan_exec::run_plan(r.plan, in).at("logits");
  const double d_ref = rel_diff(got, want), d_torch = rel_diff(got, torch_logits);
  std::printf("%s: %zu nodes -> %zu kernels; plan vs reference %.3g, vs PyTorch %.3g (relative to max |logit|)\n",
              variant.c_str(), r.summary.nodes_before, r.summary.kernels, d_ref, d_torch);
  EXPECT_LE(d_ref, 1e-5);
  EXPECT_LE(d_torch, 1e-4);
}

TEST(CompileOnnx, Opset13BatchNormKept) { check("op13_keepbn", true); }
TEST(CompileOnnx, Opset17BatchNormFolded) { check("op17_folded", false); }

}  // namespace
}  // namespace vilrt::testing
