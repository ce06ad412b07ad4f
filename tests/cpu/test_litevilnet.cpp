// LiteViLNet (96x320) compiled by the compiler, run by the CPU backend at every ISA level this CPU
// supports, FP32 and FP16-storage plans, plain and NC4HW4 layouts, against the reference executor on
// the uncompiled graph.
#include <gtest/gtest.h>

#include <cmath>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/isa.h"
#include "litevilnet_fixture.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

// The shared LiteViLNet case (tests/common/litevilnet_fixture.h).
const ir::Graph& net() { return fixtures::litevilnet_96x320(); }
const std::map<std::string, Tensor>& inputs() { return fixtures::litevilnet_inputs(); }
const Tensor& reference() { return fixtures::litevilnet_reference_logits(); }

double rel_diff(std::span<const float> a, const Tensor& r) {
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < r.data.size(); ++i) {
    d = std::max(d, double(std::fabs(a[i] - r.data[i])));
    m = std::max(m, double(std::fabs(r.data[i])));
  }
  return d / m;
}

struct Case {
  bool fp16;
  compiler::LayoutPolicy layout;
  rt::CpuIsa isa;
};

class LiteViLNetCpu : public ::testing::TestWithParam<Case> {};

TEST_P(LiteViLNetCpu, MatchesReferenceExecutor) {
  const Case c = GetParam();
  if (!cpu::isa_supported(c.isa)) GTEST_SKIP() << "CPU lacks " << rt::to_string(c.isa);
  compiler::CompileOptions co;
  co.fp16 = c.fp16;
  co.layout = c.layout;
  auto plan = compiler::compile(net(), co).plan;
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.cpu.isa = c.isa;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(plan), eo);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : inputs()) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  const double rd = rel_diff(ctx->output("logits"), reference());
  EXPECT_LT(rd, c.fp16 ? 2e-2 : 1e-4) << engine->describe();
  // every kernel on a fast path, NC4HW4 plans included (run as plain by the CPU backend)
  EXPECT_NE(engine->describe().find("(0 on the reference fallback"), std::string::npos) << engine->describe();
  if (c.layout == compiler::LayoutPolicy::Auto)
    EXPECT_EQ(engine->describe().find(" 0 NC4HW4 bindings run as plain"), std::string::npos) << engine->describe();
}

INSTANTIATE_TEST_SUITE_P(All, LiteViLNetCpu,
                         ::testing::Values(Case{false, compiler::LayoutPolicy::Plain, rt::CpuIsa::Avx512},
                                           Case{false, compiler::LayoutPolicy::Plain, rt::CpuIsa::Avx2},
                                           Case{false, compiler::LayoutPolicy::Plain, rt::CpuIsa::Scalar},
                                           Case{false, compiler::LayoutPolicy::Packed, rt::CpuIsa::Auto},
                                           Case{true, compiler::LayoutPolicy::Plain, rt::CpuIsa::Auto},
                                           Case{true, compiler::LayoutPolicy::Packed, rt::CpuIsa::Auto}));

}  // namespace
}  // namespace vilrt
