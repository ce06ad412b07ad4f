#include "harness.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "vilrt/compiler/passes.h"
#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/executor.h"

#ifndef VILRT_TEST_CPU_THREADS
#define VILRT_TEST_CPU_THREADS 2
#endif

namespace vilrt::conformance {

int cpu_threads() { return VILRT_TEST_CPU_THREADS; }

compiler::CompileOptions compile_options(const Config& c) {
  compiler::CompileOptions co;
  co.backend = c.target == Target::Vulkan ? plan::Backend::Vulkan : plan::Backend::Cpu;
  co.fp16 = c.regime != Regime::Fp32;
  co.layout = c.layout;
  co.concat_elimination = false;
  bool kept = false;
  for (const auto& p : compiler::default_pipeline()) {
    if (std::string(p.name).rfind("dead-code", 0) == 0) kept = true;
    else co.disable_passes.push_back(p.name);
  }
  // A renamed pass must not silently turn the filter into "everything off".
  if (!kept) throw std::logic_error("compiler::default_pipeline() has no pass named dead-code*; update tests/conformance/harness.cpp");
  return co;
}

plan::Plan compile_case(const Built& b, const Config& c) {
  plan::Plan p = compiler::compile(b.g, compile_options(c)).plan;
  if (c.regime == Regime::Fp16Arith)
    for (auto& k : p.kernels)
      if (k.storage == plan::DType::F16) k.accumulate = plan::DType::F16;
  return p;
}

Tensor truth(const Built& b) {
  ref::Executor ex(b.g);
  return ex.run(b.feeds).at(b.g.outputs.at(0));
}

std::vector<float> run_engine(const rt::Engine& e, const Built& b) {
  auto ctx = e.create_context();
  for (const auto& [name, t] : b.feeds) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  const auto out = ctx->output(b.g.outputs.at(0));
  return {out.begin(), out.end()};
}

void expect_close(const std::vector<float>& out, const Tensor& want, Regime r, const std::string& what) {
  size_t worst = 0;
  const double e = rel_error(out.data(), out.size(), want, &worst);
  ASSERT_EQ(out.size(), want.data.size()) << what;
  EXPECT_LE(e, tolerance(r)) << what << ": normwise relative error " << e << " (bound " << tolerance(r) << "); worst element " << worst
                             << ": got " << out[worst] << ", reference " << want.data[worst];
}

void check_reference(const Case& cs) {
  const Built b = cs.build();
  const Tensor want = truth(b);
  for (Regime r : {Regime::Fp32, Regime::Fp16Storage})
    for (auto lay : {compiler::LayoutPolicy::Plain, compiler::LayoutPolicy::Packed}) {
      Config c{Target::Reference, r, rt::CpuIsa::Auto, lay};
      const plan::Plan p = compile_case(b, c);
      const Tensor got = plan_exec::run_plan(p, b.feeds).at(b.g.outputs.at(0));
      expect_close(got.data, want, r, cs.name + " on " + c.str());
    }
}

void check_cpu(const Case& cs, const Config& c) {
  if (!cpu::isa_supported(c.isa)) GTEST_SKIP() << "this CPU lacks " << rt::to_string(c.isa);
  const bool bf16 = c.regime == Regime::Bf16Dot;
  if (bf16 && !cpu::cpu_features().avx512bf16) GTEST_SKIP() << "this CPU lacks avx512_bf16";
  const Built b = cs.build();
  const Tensor want = truth(b);
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = cpu_threads();
  eo.cpu.isa = c.isa;
  eo.cpu.bf16 = bf16;
  eo.log_config = false;
  auto engine = rt::Engine::create(compile_case(b, c), eo);
  const std::vector<float> got = run_engine(*engine, b);
  const std::string what = cs.name + " on " + c.str();
  // What ran: the CPU segment for the engine's plan under the engine's backend options.
  rt::BackendOptions bo;
  bo.threads = eo.threads;
  bo.cpu = eo.cpu;
  const plan::Plan& pl = engine->plan();
  const auto seg = cpu::make_backend()->prepare(pl, 0, uint32_t(pl.kernels.size()), {}, bo);
  const std::vector<cpu::KernelImpl> impls = cpu::kernel_impls(*seg);
  ASSERT_EQ(impls.size(), pl.kernels.size());
  int fallbacks = 0;
  std::vector<bool> seen(cs.fallbacks.size(), false);
  for (const auto& ki : impls) {
    const plan::Kernel& kn = pl.kernels[ki.kernel];
    const std::string kw = fmt::format("{}: kernel {} '{}' ({})", what, ki.kernel, kn.name, plan::kernel_kind_name(kn.kind));
    // Winograd takes precedence over BF16 dot products where it applies.
    if (bf16 && plan::is_conv_kind(kn.kind)) EXPECT_EQ(ki.impl == "conv_gemm_bf16", cs.bf16 && !cs.winograd) << kw << " ran " << ki.impl;
    if (plan::is_conv_kind(kn.kind)) EXPECT_EQ(ki.impl == "conv_winograd", cs.winograd) << kw << " ran " << ki.impl;
    if (ki.impl != "reference") continue;
    ++fallbacks;
    bool expected = false;
    for (size_t f = 0; f < seen.size(); ++f) {
      const auto& ef = cs.fallbacks[f];
      if (ef.target == Target::Cpu && ef.when(c) && ki.fallback.find(ef.reason) != std::string::npos) expected = seen[f] = true;
    }
    EXPECT_TRUE(expected) << kw << " ran the reference fallback instead of a fast path: " << ki.fallback;
  }
  for (size_t f = 0; f < seen.size(); ++f)
    if (cs.fallbacks[f].target == Target::Cpu && cs.fallbacks[f].when(c))
      EXPECT_TRUE(seen[f]) << what << ": expected a reference fallback (" << cs.fallbacks[f].reason << ") that did not happen";
  // The engine reports the same count (its segment is the one asked above, prepared the same way).
  EXPECT_NE(engine->describe().find(fmt::format("({} on the reference fallback", fallbacks)), std::string::npos) << engine->describe();
  expect_close(got, want, c.regime, what + "; " + engine->describe());
}

}  // namespace vilrt::conformance
