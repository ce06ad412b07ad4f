// Per-op ONNX cases exported from PyTorch at opsets 11/13/17 (models/python/onnx_op_cases.py, run
// at build time into <build>/onnx_cases): import, check the IR ops the import must produce, run the
// reference executor and compare with PyTorch's outputs:
//   max |got - want| <= atol + rtol * max|want|   (atol, rtol from the manifest: 1e-5, 1e-5).
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "common.h"
#include "vilrt/ir/stats.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"

namespace fs = std::filesystem;
using namespace vilrt;

namespace {

const fs::path kDir = fs::path(VILRT_BINARY_DIR) / "onnx_cases";

struct Case {
  std::string id;
  nlohmann::json j;
};

std::vector<Case> load_cases() {
  std::ifstream f(kDir / "manifest.json");
  if (!f) return {Case{"manifest_missing", {}}};
  const auto m = nlohmann::json::parse(f);
  std::vector<Case> r;
  for (const auto& c : m.at("cases"))
    r.push_back({c.at("name").get<std::string>() + "_op" + std::to_string(c.at("opset").get<int>()), c});
  return r;
}

Shape shape_of(const nlohmann::json& j) { return j.get<std::vector<int64_t>>(); }

class onnx_ops : public ::testing::TestWithParam<Case> {};

TEST_P(onnx_ops, MatchesPyTorch) {
  const Case& c = GetParam();
  ASSERT_FALSE(c.j.is_null()) << "no manifest in " << kDir << " (the onnx_op_cases build step did not run)";
  const ir::Graph g = onnx::import_onnx(kDir / c.j.at("file").get<std::string>());
  const auto hist = ir::op_histogram(g);
  for (const auto& op : c.j.at("ir_ops")) EXPECT_GT(hist.count(op.get<std::string>()), 0u) << "IR op " << op << " missing";
  std::map<std::string, Tensor> inputs;
  for (const auto& in : c.j.at("inputs"))
    inputs[in.at("name")] = load_raw_f32(kDir / in.at("file").get<std::string>(), shape_of(in.at("shape")));
  const auto out = ref::Executor(g).run(inputs);
  const double atol = c.j.at("atol"), rtol = c.j.at("rtol");
  for (const auto& o : c.j.at("outputs")) {
    const std::string name = o.at("name");
    const Tensor want = load_raw_f32(kDir / o.at("file").get<std::string>(), shape_of(o.at("shape")));
    ASSERT_TRUE(out.count(name)) << "output " << name;
    const Tensor& got = out.at(name);
    ASSERT_EQ(got.shape, want.shape) << name;
    const auto d = onnx_test::diff(got, want);
    EXPECT_LE(d.max_abs, atol + rtol * d.max_ref) << name << ": max|want| " << d.max_ref << ", mean diff " << d.mean_abs;
  }
}

INSTANTIATE_TEST_SUITE_P(PyTorch, onnx_ops, ::testing::ValuesIn(load_cases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.id; });

}  // namespace
