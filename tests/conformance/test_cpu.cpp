// The conformance table (case_table.h) on the reference plan executor and on the CPU backend: every
// case at every ISA level built for this architecture (x86-64: avx512, avx2, scalar; aarch64:
// neon-fp16, neon, scalar; a level this CPU lacks is reported as skipped), FP32 and FP16 storage,
// plain NCHW and (a sample) NC4HW4, BF16 dot products for the convs; each asserts which CPU
// implementation ran (cpu::kernel_impls). Plus the completeness of the table for both backends.
// VILRT_CONFORMANCE_SLOW=1 builds the slow part (the large cases marked slow) instead of the fast one.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include <fmt/format.h>

#include "harness.h"
#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

#ifndef VILRT_CONFORMANCE_SLOW
#define VILRT_CONFORMANCE_SLOW 0
#endif

namespace vilrt::conformance {
namespace {

using ir::OpType;

struct Param {
  size_t index;  // into cases()
  Config c;
};

std::vector<size_t> selected() {
  std::vector<size_t> v;
  for (size_t i = 0; i < cases().size(); ++i)
    if (cases()[i].slow == bool(VILRT_CONFORMANCE_SLOW)) v.push_back(i);
  return v;
}

std::string name_of(const Param& p) {
  std::string s = cases()[p.index].name + "_" + regime_name(p.c.regime) + "_" + rt::to_string(p.c.isa) +
                  (p.c.layout == compiler::LayoutPolicy::Packed ? "_nc4hw4" : "");
  for (char& ch : s)
    if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
}

std::vector<Param> cpu_params() {
  std::vector<Param> v;
#if defined(__aarch64__)
  const rt::CpuIsa levels[] = {rt::CpuIsa::NeonFp16, rt::CpuIsa::Neon, rt::CpuIsa::Scalar};
#else
  const rt::CpuIsa levels[] = {rt::CpuIsa::Avx512, rt::CpuIsa::Avx2, rt::CpuIsa::Scalar};
#endif
  const auto P = compiler::LayoutPolicy::Plain, Q = compiler::LayoutPolicy::Packed;
  size_t n = 0;
  for (size_t i : selected()) {
    const Case& cs = cases()[i];
    if (!cs.cpu) continue;
    for (rt::CpuIsa isa : levels)
      for (Regime r : {Regime::Fp32, Regime::Fp16Storage}) v.push_back({i, {Target::Cpu, r, isa, P}});
    if (n++ % 7 == 0) v.push_back({i, {Target::Cpu, Regime::Fp32, rt::CpuIsa::Auto, Q}});
    // BF16 dot products (FP16 storage) on the dense and pointwise convs
    if (cs.name.rfind("conv", 0) == 0 || cs.name.rfind("pointwise", 0) == 0 || cs.name.rfind("wino", 0) == 0)
      v.push_back({i, {Target::Cpu, Regime::Bf16Dot, rt::CpuIsa::Avx512, P}});
  }
  return v;
}

class ConformanceCpu : public ::testing::TestWithParam<Param> {};

TEST_P(ConformanceCpu, MatchesReference) { check_cpu(cases()[GetParam().index], GetParam().c); }

INSTANTIATE_TEST_SUITE_P(All, ConformanceCpu, ::testing::ValuesIn(cpu_params()),
                         [](const ::testing::TestParamInfo<Param>& i) { return name_of(i.param); });

// The reference plan executor (plan_exec) on every case's plans: FP32 / FP16 storage, plain / NC4HW4.
class ConformanceReference : public ::testing::TestWithParam<size_t> {};

TEST_P(ConformanceReference, PlanMatchesGraph) { check_reference(cases()[GetParam()]); }

INSTANTIATE_TEST_SUITE_P(All, ConformanceReference, ::testing::ValuesIn(selected()),
                         [](const ::testing::TestParamInfo<size_t>& i) { return cases()[i.param].name; });

#if !VILRT_CONFORMANCE_SLOW
// A plan compiled with precision bf16 asks for the BF16 dot products itself (no engine option): the
// hidden conv runs them where the CPU has avx512_bf16, the conv writing the graph output is an FP32
// island ("logits conv") and keeps the FP32 kernel; the result stays within the BF16 bound.
TEST(ConformanceCpuPlan, Bf16PlanRunsBf16DotsOutsideItsIslands) {
  Builder b;
  const auto x = b.in({1, 40, 9, 13});
  const ir::Attrs a3 = {{"strides", std::vector<int64_t>{1, 1}}, {"pads", std::vector<int64_t>{1, 1, 1, 1}}, {"activation", std::string("relu")}};
  const auto h = b.b.g.add_node(OpType::FusedConv, "hidden", {x, b.w({48, 40, 3, 3}), b.w({48})}, a3);
  b.b.g.add_output(b.b.g.add_node(OpType::FusedConv, "logits", {h, b.w({1, 48, 1, 1}), b.w({1})}, {{"activation", std::string("none")}}));
  ir::verify(b.b.g);
  compiler::CompileOptions co = compile_options({Target::Cpu, Regime::Fp32});
  co.bf16 = true;
  auto plan = compiler::compile(b.b.g, co).plan;
  ASSERT_TRUE(plan.bf16);
  rt::BackendOptions bo;
  bo.threads = cpu_threads();
  const auto seg = cpu::make_backend()->prepare(plan, 0, uint32_t(plan.kernels.size()), {}, bo);
  const bool dots = cpu::isa_supported(rt::CpuIsa::Avx512) && cpu::cpu_features().avx512bf16;
  int convs = 0;
  for (const auto& ki : cpu::kernel_impls(*seg)) {
    const plan::Kernel& kn = plan.kernels[ki.kernel];
    if (!plan::is_conv_kind(kn.kind)) continue;
    ++convs;
    if (kn.fp32_reason == "logits conv") EXPECT_NE(ki.impl, "conv_gemm_bf16") << kn.name;
    else EXPECT_EQ(ki.impl == "conv_gemm_bf16", dots) << kn.name << " ran " << ki.impl;
  }
  EXPECT_EQ(convs, 2);
  const Tensor want = truth(b.b);
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = cpu_threads();
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(plan), eo);
  EXPECT_EQ(engine->describe().find("+bf16") != std::string::npos, dots) << engine->describe();
  expect_close(run_engine(*engine, b.b), want, Regime::Bf16Dot, "bf16 plan");
}

// The per-kernel flag decides, not a channel rule: a bf16 plan compiled with every dense conv as a
// BF16 candidate (what the calibration starts from) runs a 20-output-channel stride-1 3x3 on the BF16
// row path, which the default rule (from 32 output channels) leaves on FP32 dot products (15 input
// channels: below Winograd's 16, which would take it first). A 1x1 with 24 outputs has no BF16 path
// under 32 (im2col / direct) and keeps the FP32 kernel either way.
TEST(ConformanceCpuPlan, Bf16KernelFlagsChooseTheConvs) {
  Builder b;
  const auto x = b.in({1, 15, 7, 130});
  // a 5x5: Winograd (which runs first) takes no 5x5, so it stays on the BF16 row path
  const ir::Attrs a5 = {{"strides", std::vector<int64_t>{1, 1}}, {"pads", std::vector<int64_t>{2, 2, 2, 2}}, {"activation", std::string("relu")}};
  const auto h = b.b.g.add_node(OpType::FusedConv, "narrow5x5", {x, b.w({20, 15, 5, 5}), b.w({20})}, a5);
  const auto q = b.b.g.add_node(OpType::FusedConv, "narrow1x1", {h, b.w({24, 20, 1, 1}), b.w({24})}, {{"activation", std::string("relu")}});
  b.b.g.add_output(b.b.g.add_node(OpType::FusedConv, "logits", {q, b.w({1, 24, 1, 1}), b.w({1})}, {{"activation", std::string("none")}}));
  ir::verify(b.b.g);
  const Tensor want = truth(b.b);
  const bool dots = cpu::isa_supported(rt::CpuIsa::Avx512) && cpu::cpu_features().avx512bf16;
  for (bool all : {false, true}) {
    compiler::CompileOptions co = compile_options({Target::Cpu, Regime::Fp32});
    co.bf16 = true;
    co.bf16_all_convs = all;
    auto plan = compiler::compile(b.b.g, co).plan;
    rt::BackendOptions bo;
    bo.threads = cpu_threads();
    const auto seg = cpu::make_backend()->prepare(plan, 0, uint32_t(plan.kernels.size()), {}, bo);
    for (const auto& ki : cpu::kernel_impls(*seg)) {
      const plan::Kernel& kn = plan.kernels[ki.kernel];
      if (!plan::is_conv_kind(kn.kind)) continue;
      EXPECT_EQ(kn.bf16, all && kn.name != "logits") << kn.name;
      EXPECT_EQ(ki.impl == "conv_gemm_bf16", dots && all && kn.name == "narrow5x5") << kn.name << " ran " << ki.impl;
    }
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = cpu_threads();
    eo.log_config = false;
    auto engine = rt::Engine::create(std::move(plan), eo);
    expect_close(run_engine(*engine, b.b), want, all ? Regime::Bf16Dot : Regime::Fp16Storage,
                 all ? "bf16 plan, all convs candidates" : "bf16 plan, default rule");
  }
}

// Every plan kernel kind (the op table's VILRT_KERNEL_KIND list) is produced by at least one case
// that the backend runs, or listed here as unsupported on it with the reason.
std::set<plan::KernelKind> kinds_covered(Target t) {
  std::set<plan::KernelKind> seen;
  for (const auto& cs : cases()) {
    if (t == Target::Cpu && !cs.cpu) continue;
    const Built b = cs.build();
    for (auto lay : {compiler::LayoutPolicy::Plain, compiler::LayoutPolicy::Packed})
      for (Regime r : {Regime::Fp32, Regime::Fp16Storage})
        for (const auto& k : compile_case(b, {t, r, rt::CpuIsa::Auto, lay}).kernels) seen.insert(k.kind);
  }
  return seen;
}

void expect_complete(Target t, const std::map<plan::KernelKind, std::string>& unsupported) {
  const auto seen = kinds_covered(t);
  std::string missing;
  for (int k = 0; k < int(plan::KernelKind::kCount); ++k) {
    const auto kind = plan::KernelKind(k);
    const bool listed = unsupported.count(kind) > 0;
    if (!seen.count(kind) && !listed) missing += std::string(" ") + plan::kernel_kind_name(kind);
    EXPECT_FALSE(seen.count(kind) && listed) << plan::kernel_kind_name(kind) << " is covered but listed as unsupported";
  }
  EXPECT_TRUE(missing.empty()) << "kernel kinds no conformance case runs on " << target_name(t) << ":" << missing;
}

// FallbackPolicy::Strict: a case the table lists as a CPU reference fallback is refused at engine
// creation, naming its kernel; the same plan loads under AllowCpu (checked by ConformanceCpu).
TEST(ConformanceCpuPlan, StrictRefusesTheReferenceFallback) {
  int checked = 0;
  for (const auto& cs : cases()) {
    Config c;
    c.target = Target::Cpu;
    bool listed = false;
    for (const auto& f : cs.fallbacks) listed = listed || (f.target == Target::Cpu && f.when(c));
    if (!listed || cs.slow) continue;
    const Built b = cs.build();
    const plan::Plan pl = compile_case(b, c);
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = cpu_threads();
    eo.log_config = false;
    eo.fallback = rt::FallbackPolicy::Strict;
    try {
      (void)rt::Engine::create(pl, eo);
      ADD_FAILURE() << cs.name << ": Strict accepted a plan with a kernel on the CPU's reference fallback";
    } catch (const Error& e) {
      EXPECT_EQ(e.category(), ErrorCategory::Unsupported) << cs.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("reference fallback"), std::string::npos) << e.what();
      bool named = false;
      for (const auto& k : pl.kernels) named = named || std::string(e.what()).find("'" + k.name + "'") != std::string::npos;
      EXPECT_TRUE(named) << "the message names no kernel of the plan: " << e.what();
    }
    ++checked;
  }
  EXPECT_GE(checked, 1) << "the table lists no CPU reference fallback to check Strict with";
}

// The large sizes: at least one case per kind (matmul, softmax, mean, element-wise) beyond the
// device limits stays in the fast suite; the others may be slow.
TEST(ConformanceTable, EveryLargeKindHasAFastCase) {
  const std::vector<std::pair<const char*, std::set<OpType>>> kinds = {
      {"matmul", {OpType::MatMul}},
      {"softmax", {OpType::Softmax}},
      {"reduce", {OpType::ReduceMean, OpType::GlobalAveragePool}},
      {"element-wise", {OpType::Sigmoid, OpType::Add, OpType::Mul, OpType::Relu, OpType::HardSwish}}};
  for (const auto& [kind, ops] : kinds) {
    int fast = 0;
    for (const auto& cs : cases())
      if (cs.large && !cs.slow && ops.count(cs.build().g.nodes.at(0).op)) ++fast;
    EXPECT_GE(fast, 1) << "no large " << kind << " case in the fast suite";
  }
}

TEST(ConformanceCompleteness, Cpu) { expect_complete(Target::Cpu, {}); }
TEST(ConformanceCompleteness, Reference) {
  expect_complete(Target::Reference, {});
  for (int k = 0; k < int(plan::KernelKind::kCount); ++k) {
    const auto& info = plan::kernel_kind_info(plan::KernelKind(k));
    if (info.op) EXPECT_TRUE(ref::has_kernel(*info.op)) << info.name << " has no reference kernel";
  }
}
#endif

}  // namespace
}  // namespace vilrt::conformance
