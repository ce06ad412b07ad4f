// NaN visibility: one NaN (or Inf) pixel in an input, or one NaN weight, of LiteViLNet must reach the
// logits on every backend, as it does in PyTorch. There the network's global pooling and attention
// spread a single NaN input pixel (rgb or geo) to every logit (models/python/litevilnet.py, eval
// mode: all 30,720 logits at 96x320): a backend whose clamps or max-reductions drop NaN hides a
// sensor fault from the robot and gives finite, wrong logits instead. The suite runs the 64x96
// network (seeded weights, seed 3), where the same holds, to keep 8 backends x 4 cases short.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct Backend {
  const char* name;  // "reference" (graph executor), "plan_exec" (reference kernels over the plan), "cpu", "vulkan"
  rt::CpuIsa isa = rt::CpuIsa::Auto;
  bool fp16 = false;
  const char* label;
};
void PrintTo(const Backend& b, std::ostream* os) { *os << b.label; }  // ctest lists the label, not the bytes

const ir::Graph& net() {
  static const ir::Graph g = [] {
    models::LiteViLNetOptions o;
    o.height = 64;
    o.width = 96;
    o.seed = 3;
    return models::build_litevilnet(o);
  }();
  return g;
}

const std::map<std::string, Tensor>& clean_inputs() {
  static const auto in = [] {
    std::map<std::string, Tensor> m;
    uint64_t seed = 11;
    for (const auto& i : net().inputs) {
      Tensor t(i.shape);
      fill_uniform(t, seed++, -2.f, 2.f);
      m[i.name] = std::move(t);
    }
    return m;
  }();
  return in;
}

std::map<std::string, Tensor> inputs_with(const std::string& which, float value) {
  auto in = clean_inputs();
  Tensor& t = in.at(which);
  // one pixel of channel 1, away from the borders
  const int64_t H = t.shape[2], W = t.shape[3];
  t.data[size_t(1 * H * W + (H / 2) * W + W / 3)] = value;
  return in;
}

size_t count_nan(std::span<const float> v) {
  size_t n = 0;
  for (float x : v) n += std::isnan(x) ? 1 : 0;
  return n;
}

// Runs the graph `g` on backend `b`; the logits, or nullopt (with a skip) when the backend is absent.
std::optional<std::vector<float>> run_on(const Backend& b, const ir::Graph& g, const std::map<std::string, Tensor>& in) {
  if (std::string(b.name) == "reference") {
    const auto out = ref::Executor(g).run(in).at("logits");
    return out.data;
  }
  if (std::string(b.name) == "plan_exec") {
    compiler::CompileOptions co;
    co.fp16 = b.fp16;
    return plan_exec::run_plan(compiler::compile(g, co).plan, in).at("logits").data;
  }
  if (b.isa != rt::CpuIsa::Auto && !cpu::isa_supported(b.isa)) return std::nullopt;
  compiler::CompileOptions co;
  co.fp16 = b.fp16;
  auto plan = compiler::compile(g, co).plan;
  rt::EngineOptions eo;
  eo.backend = b.name;
  eo.fallback = rt::FallbackPolicy::Strict;
  eo.threads = 2;
  eo.cpu.isa = b.isa;
  eo.vulkan.pipeline_cache_dir = "-";
  eo.log_config = false;
  std::shared_ptr<const rt::Engine> engine;
  try {
    engine = rt::Engine::create(std::move(plan), eo);
  } catch (const Error& e) {
    if (e.category() == ErrorCategory::Device) return std::nullopt;
    throw;
  }
  auto ctx = engine->create_context();
  for (const auto& [name, t] : in) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  const auto o = ctx->output("logits");
  return std::vector<float>(o.begin(), o.end());
}

class NanVisible : public ::testing::TestWithParam<Backend> {};

TEST_P(NanVisible, CleanInputsGiveFiniteLogits) {
  const auto out = run_on(GetParam(), net(), clean_inputs());
  if (!out) GTEST_SKIP() << GetParam().label << " is not available here";
  EXPECT_EQ(count_nan(*out), 0u);
}

TEST_P(NanVisible, OneNanPixelInEitherInputMakesEveryLogitNan) {
  for (const char* which : {"rgb", "geo"}) {
    const auto out = run_on(GetParam(), net(), inputs_with(which, kNaN));
    if (!out) GTEST_SKIP() << GetParam().label << " is not available here";
    EXPECT_EQ(count_nan(*out), out->size()) << "NaN pixel in " << which << " on " << GetParam().label;
  }
}

TEST_P(NanVisible, OneInfPixelGivesNonFiniteLogits) {
  // +Inf through BatchNorm / ReLU stays +Inf, and the pooled means and attention turn it into NaN
  // (Inf - Inf, 0 * Inf) downstream: at least one logit must be non-finite.
  const auto out = run_on(GetParam(), net(), inputs_with("rgb", std::numeric_limits<float>::infinity()));
  if (!out) GTEST_SKIP() << GetParam().label << " is not available here";
  size_t nonfinite = 0;
  for (float x : *out) nonfinite += std::isfinite(x) ? 0 : 1;
  EXPECT_GT(nonfinite, 0u) << GetParam().label;
}

TEST_P(NanVisible, OneNanWeightMakesLogitsNan) {
  // one NaN in the weight of the first convolution the network runs (the RGB stem)
  ir::Graph g = net();
  std::string weight;
  for (const auto& n : g.nodes)
    if (n.op == ir::OpType::Conv && n.inputs.size() > 1 && g.is_weight(n.inputs[1])) { weight = n.inputs[1]; break; }
  ASSERT_FALSE(weight.empty());
  g.weights.at(weight).data[3] = kNaN;
  const auto out = run_on(GetParam(), g, clean_inputs());
  if (!out) GTEST_SKIP() << GetParam().label << " is not available here";
  EXPECT_EQ(count_nan(*out), out->size()) << GetParam().label << ", NaN in " << weight;
}

INSTANTIATE_TEST_SUITE_P(All, NanVisible,
                         ::testing::Values(Backend{"reference", rt::CpuIsa::Auto, false, "reference"},
                                           Backend{"plan_exec", rt::CpuIsa::Auto, false, "plan_exec"},
                                           Backend{"cpu", rt::CpuIsa::Avx512, false, "cpu_avx512"},
                                           Backend{"cpu", rt::CpuIsa::Avx2, false, "cpu_avx2"},
                                           Backend{"cpu", rt::CpuIsa::Scalar, false, "cpu_scalar"},
                                           Backend{"cpu", rt::CpuIsa::Auto, true, "cpu_fp16"},
                                           Backend{"vulkan", rt::CpuIsa::Auto, false, "vulkan"},
                                           Backend{"vulkan", rt::CpuIsa::Auto, true, "vulkan_fp16"}),
                         [](const auto& i) { return std::string(i.param.label); });

}  // namespace
}  // namespace vilrt
