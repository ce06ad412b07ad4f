// The generic kernel harness: every plan kernel kind the CPU backend runs, on odd shapes (channel
// counts 3, 13, 24, 960 where cheap; odd spatial sizes; rows wide enough for the direct paths),
// compiled from a one-node graph to a single-kernel plan (the real compiler, every graph pass off
// but dead-code removal: passes.h), run by the CPU backend at every ISA level this CPU supports, in
// FP32 and FP16 storage, and compared with ref::run_node on the same node.
// What ran is asserted too (cpu::kernel_impls): a kernel on the reference fallback fails the case
// unless its Spec lists that fallback with the reason; BF16 runs must pick the BF16 conv exactly for
// the convs above its thresholds, and the other runs Winograd exactly for the convs it takes.
// Bounds: FP32  max|cpu - ref| <= 1e-4 * max|ref|.
//         FP16 storage (inputs, weights, intermediate and output storage rounded to binary16, FP32
//         arithmetic): max|cpu - ref| <= 1e-2 * max|ref| (binary16 keeps 11 bits: 4.9e-4 relative per
//         rounding; a few roundings plus the K-term sums of convs stay well inside 1e-2).
//         BF16 dot products (EngineOptions::cpu.bf16; conv inputs and weights rounded to bfloat16,
//         8 bits, 3.9e-3 relative each, FP32 sums): <= 3e-2 * max|ref|.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include <fmt/format.h>

#include "passes.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/ir/graph.h"
#include "vilrt/reference/kernels.h"
#include "vilrt/runtime/engine.h"

// CPU threads of the engines under test (the aarch64 lean build's qemu run sets 1: see tests/deploy).
#ifndef VILRT_TEST_CPU_THREADS
#define VILRT_TEST_CPU_THREADS 2
#endif

namespace vilrt {
namespace {

using ir::OpType;

Tensor rnd(Shape s, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, lo, hi);
  return t;
}

// One node: activation inputs become graph inputs, the rest weights.
struct OneNode {
  ir::Graph g;
  std::map<std::string, Tensor> feeds;
};

struct Param {
  size_t spec;
  bool fp16;
  bool bf16 = false;
  rt::CpuIsa isa;
  compiler::LayoutPolicy layout;
};

// A reference fallback a case expects (the fast path refuses the kernel by design): on which runs,
// and the reason the backend must report (a substring of cpu::KernelImpl::fallback).
struct ExpectedFallback {
  std::function<bool(const Param&)> when;
  std::string reason;
};

struct Spec {
  std::string name;
  std::function<OneNode()> build;
  // Every other reference fallback fails the case: the fast path must run what the case names.
  std::vector<ExpectedFallback> fallbacks = {};
  // Under EngineOptions::cpu.bf16 the conv must run the BF16 dot-product kernel (GEMM convs with
  // Cout/groups >= 32 and K = Cin/groups*kh*kw >= 64), else the FP32 one.
  bool bf16 = false;
  // Without BF16 the conv must run Winograd F(4x4, 3x3) (dense 3x3 stride 1, >= 32 channels in and
  // out: cpu::winograd_eligible), else the GEMM conv; under BF16 the BF16 kernel takes precedence.
  bool winograd = false;
};

class Builder {
 public:
  OneNode n;
  uint64_t seed = 1;
  std::string in(Shape s, float lo = -1.f, float hi = 1.f) {
    const std::string name = "x" + std::to_string(n.feeds.size());
    n.g.add_input(name, s);
    n.feeds[name] = rnd(s, seed++, lo, hi);
    return name;
  }
  std::string w(Shape s, float lo = -1.f, float hi = 1.f) {
    const std::string name = "w" + std::to_string(n.g.weights.size());
    n.g.add_weight(name, rnd(std::move(s), seed++ + 100, lo, hi));
    return name;
  }
  OneNode done(OpType op, std::vector<std::string> ins, ir::Attrs a = {}) {
    n.g.add_output(n.g.add_node(op, "k", std::move(ins), std::move(a)));
    ir::verify(n.g);
    return std::move(n);
  }
};

ir::Attrs conv_attrs(int64_t k, int64_t s, int64_t groups, const std::string& act, int64_t dil = 1) {
  const int64_t p = dil * (k - 1) / 2;
  return {{"strides", std::vector<int64_t>{s, s}}, {"pads", std::vector<int64_t>{p, p, p, p}},
          {"dilations", std::vector<int64_t>{dil, dil}}, {"group", groups}, {"activation", act}, {"alpha", 0.2f}, {"beta", 0.5f}};
}

Spec conv(std::string name, int64_t cin, int64_t cout, int64_t h, int64_t w, int64_t k, int64_t s, int64_t groups, std::string act,
          bool res = false, bool blend = false, int64_t dil = 1, bool bias = true) {
  const bool depthwise = groups == cin && groups == cout;
  const bool bf16 = !depthwise && cout / groups >= 32 && cin / groups * k * k >= 64;
  const int64_t pd = dil * (k - 1) / 2;
  const bool wino = groups == 1 && k == 3 && s == 1 && dil == 1 && cin >= 32 && cout >= 32 && h + 2 * pd - 2 >= 4 && w + 2 * pd - 2 >= 4;
  return {name, [=] {
            Builder b;
            std::vector<std::string> ins{b.in({1, cin, h, w}), b.w({cout, cin / groups, k, k}), bias ? b.w({cout}) : ""};
            const int64_t p = dil * (k - 1) / 2;
            const int64_t oh = (h + 2 * p - dil * (k - 1) - 1) / s + 1, ow = (w + 2 * p - dil * (k - 1) - 1) / s + 1;
            if (res || blend) ins.push_back(res ? b.in({1, cout, oh, ow}) : "");
            if (blend) {
              ins.push_back(b.in({1, cout, oh, ow}));
              ins.push_back(b.in({1, cout, oh, ow}));
            }
            return b.done(OpType::FusedConv, ins, conv_attrs(k, s, groups, act, dil));
          }, {}, bf16, wino};
}

Spec unary(OpType op, ir::Attrs a = {}, float lo = -3.f, float hi = 3.f, std::string tag = "") {
  return {std::string(ir::op_name(op)) + tag, [=] {
            Builder b;
            return b.done(op, {b.in({1, 13, 7, 11}, lo, hi)}, a);
          }};
}

Spec binary(OpType op, Shape sb, std::string tag, float lo = -1.f) {
  return {std::string(ir::op_name(op)) + "_" + tag, [=] {
            Builder b;
            const auto a = b.in({1, 13, 7, 11}, op == OpType::Pow ? 0.1f : -1.f, 1.f);
            const auto c = b.in(sb, op == OpType::Div ? 0.5f : lo, 1.5f);
            return b.done(op, {a, c});
          }};
}

std::vector<Spec> specs() {
  std::vector<Spec> v;
  // dense convs (GEMM: implicit im2col; flat 1x1 direct; row-direct on wide rows)
  v.push_back(conv("conv3x3_13to24_17x23", 13, 24, 17, 23, 3, 1, 1, "relu"));
  v.push_back(conv("conv3x3_s2_3to16_19x29", 3, 16, 19, 29, 3, 2, 1, "hardswish"));
  v.push_back(conv("conv3x3_wide_5to13_7x101", 5, 13, 7, 101, 3, 1, 1, "sigmoid"));
  v.push_back(conv("conv5x5_wide_3to9_6x130", 3, 9, 6, 130, 5, 1, 1, "gelu"));
  v.push_back(conv("conv3x3_dil2_6to7_11x13", 6, 7, 11, 13, 3, 1, 1, "none", false, false, 2));
  v.push_back(conv("conv3x3_grouped_12to8_9x10", 12, 8, 9, 10, 3, 1, 2, "relu"));
  v.push_back(conv("conv3x3_res_8to8_9x97", 8, 8, 9, 97, 3, 1, 1, "relu", true));
  v.push_back(conv("conv3x3_blend_6to5_5x7", 6, 5, 5, 7, 3, 1, 1, "hardsigmoid", false, true));
  v.push_back(conv("conv3x3_blendres_6to5_5x7", 6, 5, 5, 7, 3, 1, 1, "sigmoid", true, true));
  v.push_back(conv("conv3x3_960to13_3x5", 960, 13, 3, 5, 3, 1, 1, "gelu_tanh"));
  v.push_back(conv("conv7x7_s2_4to6_15x17", 4, 6, 15, 17, 7, 2, 1, "relu", false, false, 1, false));
  v.push_back(conv("conv3x3_40to48_9x13", 40, 48, 9, 13, 3, 1, 1, "relu"));
  v.push_back(conv("conv3x3_oddK_15to33_11x7_res", 15, 33, 11, 7, 3, 1, 1, "hardswish", true));
  // Winograd F(4x4, 3x3): odd channel counts, partial edge tiles, tile blocks that span tile rows,
  // every epilogue, and a deep reduction (480 input channels) for the FP32 bound.
  v.push_back(conv("wino3x3_33to35_13x17_res", 33, 35, 13, 17, 3, 1, 1, "hardswish", true));
  v.push_back(conv("wino3x3_37to40_9x101_blend", 37, 40, 9, 101, 3, 1, 1, "sigmoid", false, true));
  v.push_back(conv("wino3x3_64to33_27x29_nobias", 64, 33, 27, 29, 3, 1, 1, "relu", false, false, 1, false));
  v.push_back(conv("wino3x3_480to48_7x9_blendres", 480, 48, 7, 9, 3, 1, 1, "gelu", true, true));
  v.push_back(conv("pointwise_96to40_7x9_blend", 96, 40, 7, 9, 1, 1, 1, "sigmoid", false, true));
  v.push_back(conv("pointwise_13to24_17x23", 13, 24, 17, 23, 1, 1, 1, "relu"));
  v.push_back(conv("pointwise_24to3_9x31_res", 24, 3, 9, 31, 1, 1, 1, "none", true));
  v.push_back(conv("pointwise_960to13_3x5", 960, 13, 3, 5, 1, 1, 1, "hardswish"));
  v.push_back(conv("pointwise_s2_8to5_9x11", 8, 5, 9, 11, 1, 2, 1, "relu"));
  // depthwise (interior fast paths need rows wider than 4 vectors)
  for (int64_t k : {3, 5, 7})
    for (int64_t s : {1, 2}) {
      v.push_back(conv(fmt::format("dw{}x{}_s{}_13_9x11", k, k, s), 13, 13, 9, 11, k, s, 13, "relu"));
      v.push_back(conv(fmt::format("dw{}x{}_s{}_24_8x151", k, k, s), 24, 24, 8, 151, k, s, 24, k == 7 ? "gelu" : "hardswish", s == 1));
    }
  v.push_back(conv("dw3x3_dil2_5_9x70", 5, 5, 9, 70, 3, 1, 5, "none", false, false, 2));
  // Conv1d (ECA's channel conv)
  v.push_back({"conv1d_k3_13", [] {
                 Builder b;
                 return b.done(OpType::FusedConv, {b.in({1, 1, 13}), b.w({1, 1, 3})},
                               {{"pads", std::vector<int64_t>{1, 1}}, {"strides", std::vector<int64_t>{1}}, {"activation", std::string("none")}});
               }});
  // element-wise
  for (const auto& a : ir::all_activations()) {  // every activation of the op table with an op
    if (a.act == ir::Activation::None || !a.cpu) continue;
    ir::Attrs at;
    std::string tag;
    if (a.select_attr) {
      at[a.select_attr] = std::string(a.select_value);
      if (ir::attr_default(a.op, a.select_attr) != ir::AttrValue(std::string(a.select_value))) tag = std::string("_") + a.select_value;
    }
    if (a.act == ir::Activation::HardSigmoid) at = {{"alpha", 0.25f}, {"beta", 0.4f}};
    const float r = a.act == ir::Activation::Sigmoid ? 12.f : a.op == OpType::Gelu ? 5.f : 3.f;
    v.push_back(unary(a.op, at, -r, r, tag));
  }
  v.push_back(unary(OpType::Erf, {}, -3.f, 3.f));
  v.push_back(unary(OpType::Sqrt, {}, 0.f, 4.f));
  for (OpType op : {OpType::Add, OpType::Sub, OpType::Mul, OpType::Div, OpType::Pow}) {
    v.push_back(binary(op, {1, 13, 7, 11}, "same"));
    v.push_back(binary(op, {1, 13, 1, 1}, "chan"));
  }
  v.push_back(binary(OpType::Mul, {1, 13, 1, 11}, "row"));
  v.push_back(binary(OpType::Mul, {1, 13, 7, 1}, "col"));
  v.push_back(binary(OpType::Add, {1}, "scalar"));
  v.push_back(binary(OpType::Sub, {11}, "last"));
  v.push_back({"GateBlend", [] {
                 Builder b;
                 return b.done(OpType::GateBlend, {b.in({1, 13, 7, 11}, 0.f, 1.f), b.in({1, 13, 7, 11}), b.in({1, 13, 1, 1})});
               }});
  // reductions / normalisation
  // Packed: the pooled 1x24x1x1 output is a plain view of NC4HW4 storage, which the whole-plan
  // relayout to plain refuses (runtime/cpu/src/ops/relayout.cpp), so the one-op plan stays packed
  // and its reorder and pool run on the reference (CPU plans default to the plain layout).
  const auto packed = [](const Param& p) { return p.layout == compiler::LayoutPolicy::Packed; };
  v.push_back({"GlobalAveragePool", [] { Builder b; return b.done(OpType::GlobalAveragePool, {b.in({1, 24, 7, 11})}); },
               {{packed, "NC4HW4 reorder"}, {packed, "has layout nc4hw4"}}});
  v.push_back({"ReduceMean_axis3", [] {
                 Builder b;
                 return b.done(OpType::ReduceMean, {b.in({1, 13, 7, 11})}, {{"axes", std::vector<int64_t>{3}}, {"keepdims", int64_t(1)}});
               }});
  v.push_back({"ReduceMean_axis2", [] {
                 Builder b;
                 return b.done(OpType::ReduceMean, {b.in({1, 13, 7, 37})}, {{"axes", std::vector<int64_t>{2}}, {"keepdims", int64_t(1)}});
               }});
  v.push_back({"ReduceMean_last_rank2", [] {
                 Builder b;
                 return b.done(OpType::ReduceMean, {b.in({3, 13})}, {{"axes", std::vector<int64_t>{-1}}, {"keepdims", int64_t(1)}});
               }});
  v.push_back({"Softmax_1001", [] { Builder b; return b.done(OpType::Softmax, {b.in({1, 1, 1001}, -4.f, 4.f)}, {{"axis", int64_t(-1)}}); }});
  v.push_back({"LayerNorm_13", [] {
                 Builder b;
                 return b.done(OpType::LayerNorm, {b.in({1, 13}), b.w({13}), b.w({13})}, {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}});
               }});
  v.push_back({"BatchNorm_13", [] {
                 Builder b;
                 return b.done(OpType::BatchNorm, {b.in({1, 13, 7, 11}), b.w({13}), b.w({13}), b.w({13}), b.w({13}, 0.5f, 2.f)},
                               {{"epsilon", 1e-3f}});
               }});
  // dense algebra
  v.push_back({"Gemm_transB", [] {
                 Builder b;
                 return b.done(OpType::Gemm, {b.in({1, 13}), b.w({24, 13}), b.w({24})}, {{"transB", int64_t(1)}});
               }});
  v.push_back({"Gemm_plain_alpha", [] {
                 Builder b;
                 return b.done(OpType::Gemm, {b.in({2, 13}), b.w({13, 9}), b.w({9})}, {{"alpha", 0.5f}, {"beta", 2.f}});
               }});
  v.push_back({"MatMul_row_by_mat", [] { Builder b; return b.done(OpType::MatMul, {b.in({1, 1, 13}), b.in({1, 13, 37})}); }});
  v.push_back({"MatMul_mat_by_col", [] { Builder b; return b.done(OpType::MatMul, {b.in({1, 13, 37}), b.in({1, 37, 1})}); }});
  // data movement
  v.push_back({"Concat_axis1", [] {
                 Builder b;
                 return b.done(OpType::Concat, {b.in({1, 5, 7, 11}), b.in({1, 8, 7, 11})}, {{"axis", int64_t(1)}});
               }});
  v.push_back({"Concat_axis2", [] {
                 Builder b;
                 return b.done(OpType::Concat, {b.in({1, 3, 7, 1}), b.in({1, 3, 5, 1})}, {{"axis", int64_t(2)}});
               }});
  v.push_back({"Slice_axis2_step2", [] {
                 Builder b;
                 return b.done(OpType::Slice, {b.in({1, 13, 9, 11})},
                               {{"starts", std::vector<int64_t>{1}}, {"ends", std::vector<int64_t>{8}}, {"axes", std::vector<int64_t>{2}},
                                {"steps", std::vector<int64_t>{2}}});
               }});
  v.push_back({"Transpose_0132", [] {
                 Builder b;
                 return b.done(OpType::Transpose, {b.in({1, 13, 7, 11})}, {{"perm", std::vector<int64_t>{0, 1, 3, 2}}});
               }});
  for (const char* ct : {"half_pixel", "pytorch_half_pixel", "align_corners", "asymmetric"})
    v.push_back({std::string("Resize_linear_x2_") + ct, [ct] {
                   Builder b;
                   return b.done(OpType::Resize, {b.in({1, 3, 7, 11})},
                                 {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string(ct)},
                                  {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
                 }});
  v.push_back({"Resize_nearest_x2", [] {
                 Builder b;
                 return b.done(OpType::Resize, {b.in({1, 3, 7, 11})},
                               {{"mode", std::string("nearest")}, {"coordinate_transformation_mode", std::string("asymmetric")},
                                {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
               }});
  // fused attention blocks
  v.push_back({"SqueezeExcite_24_s8", [] {
                 Builder b;
                 return b.done(OpType::SqueezeExcite, {b.in({1, 24, 7, 11}), b.w({8, 24, 1, 1}), b.w({8}), b.w({24, 8, 1, 1}), b.w({24})},
                               {{"activation", std::string("relu")}, {"gate", std::string("hardsigmoid")}, {"alpha", 1.f / 6.f}, {"beta", 0.5f}});
               }});
  v.push_back({"Eca_13_k3", [] { Builder b; return b.done(OpType::Eca, {b.in({1, 13, 7, 11}), b.w({1, 1, 3})}, {{"pad", int64_t(1)}}); }});
  v.push_back({"Eca_24_k5", [] { Builder b; return b.done(OpType::Eca, {b.in({1, 24, 5, 9}), b.w({1, 1, 5})}); }});
  v.push_back({"CoordAttention_13_m8", [] {
                 Builder b;
                 return b.done(OpType::CoordAttention,
                               {b.in({1, 13, 7, 37}), b.w({8, 13, 1, 1}), b.w({8}), b.w({13, 8, 1, 1}), b.w({13}), b.w({13, 8, 1, 1}), b.w({13})},
                               {{"activation", std::string("hardswish")}});
               }});
  v.push_back({"GlobalQueryAttention_13_N1001", [] {
                 Builder b;
                 return b.done(OpType::GlobalQueryAttention, {b.in({1, 13}), b.in({1, 13, 7, 143}, -3.f, 3.f), b.in({1, 13, 7, 143})},
                               {{"scale", 0.3f}});
               }});
  v.push_back({"Softmax_axis1", [] { Builder b; return b.done(OpType::Softmax, {b.in({1, 13, 7}, -4.f, 4.f)}, {{"axis", int64_t(1)}}); }});
  // The one case that runs the reference fallback on purpose (the CPU Gemm has no transA form):
  // the fallback itself (read_binding -> ref::run_node -> write_binding) against the reference.
  v.push_back({"Gemm_transA_reference_fallback",
               [] { Builder b; return b.done(OpType::Gemm, {b.in({13, 2}), b.w({13, 9}), b.w({9})}, {{"transA", int64_t(1)}}); },
               {{[](const Param&) { return true; }, "transA"}}});
  return v;
}

std::string param_name(const ::testing::TestParamInfo<Param>& i) {
  static const auto all = specs();
  std::string s = all[i.param.spec].name + (i.param.fp16 ? "_fp16_" : "_fp32_") + (i.param.bf16 ? "bf16dot_" : "") + rt::to_string(i.param.isa) +
                  (i.param.layout == compiler::LayoutPolicy::Packed ? "_nc4hw4" : "");
  for (char& c : s)
    if (!isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

std::vector<Param> params() {
  std::vector<Param> v;
  const size_t n = specs().size();
  // The levels built for this architecture (a level this CPU lacks is reported as skipped).
#if defined(__aarch64__)
  const rt::CpuIsa levels[] = {rt::CpuIsa::NeonFp16, rt::CpuIsa::Neon, rt::CpuIsa::Scalar};
#else
  const rt::CpuIsa levels[] = {rt::CpuIsa::Avx512, rt::CpuIsa::Avx2, rt::CpuIsa::Scalar};
#endif
  for (size_t s = 0; s < n; ++s)
    for (rt::CpuIsa isa : levels)
      for (bool fp16 : {false, true}) v.push_back({s, fp16, false, isa, compiler::LayoutPolicy::Plain});
  for (size_t s = 0; s < n; s += 7) v.push_back({s, false, false, rt::CpuIsa::Auto, compiler::LayoutPolicy::Packed});
  const auto all = specs();
  for (size_t s = 0; s < n; ++s)
    if (all[s].name.rfind("conv", 0) == 0 || all[s].name.rfind("pointwise", 0) == 0 || all[s].name.rfind("wino", 0) == 0)
      for (bool fp16 : {false, true}) v.push_back({s, fp16, true, rt::CpuIsa::Avx512, compiler::LayoutPolicy::Plain});
  return v;
}

class CpuKernel : public ::testing::TestWithParam<Param> {};

TEST_P(CpuKernel, MatchesReference) {
  const Param prm = GetParam();
  if (!cpu::isa_supported(prm.isa)) GTEST_SKIP() << "this CPU lacks " << rt::to_string(prm.isa);
  if (prm.bf16 && !cpu::cpu_features().avx512bf16) GTEST_SKIP() << "this CPU lacks avx512_bf16";
  static const auto all = specs();
  OneNode one = all[prm.spec].build();
  // reference
  const ir::Node& node = one.g.nodes.at(0);
  std::vector<const Tensor*> ins;
  for (const auto& name : node.inputs) {
    if (name.empty()) ins.push_back(nullptr);
    else if (one.g.is_weight(name)) ins.push_back(&one.g.weights.at(name));
    else ins.push_back(&one.feeds.at(name));
  }
  const Tensor want = ref::run_node(node, ins).at(0);
  // compiled single-kernel plan on the CPU backend
  compiler::CompileOptions co;
  co.fp16 = prm.fp16;
  co.layout = prm.layout;
  co.concat_elimination = false;
  co.disable_passes = testing_cpu::passes_but_dead_code();
  auto plan = compiler::compile(one.g, co).plan;
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = VILRT_TEST_CPU_THREADS;
  eo.cpu.isa = prm.isa;
  eo.cpu.bf16 = prm.bf16;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(plan), eo);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : one.feeds) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  const auto got = ctx->output(one.g.outputs[0]);
  // What ran: the CPU segment for the engine's plan under the engine's backend options.
  rt::BackendOptions bo;
  bo.threads = eo.threads;
  bo.cpu = eo.cpu;
  const plan::Plan& pl = engine->plan();
  const auto seg = cpu::make_backend()->prepare(pl, 0, uint32_t(pl.kernels.size()), {}, bo);
  const std::vector<cpu::KernelImpl> impls = cpu::kernel_impls(*seg);
  ASSERT_EQ(impls.size(), pl.kernels.size());
  int fallbacks = 0;
  std::vector<bool> seen(all[prm.spec].fallbacks.size(), false);
  for (const auto& ki : impls) {
    const plan::Kernel& kn = pl.kernels[ki.kernel];
    const std::string what = fmt::format("kernel {} '{}' ({})", ki.kernel, kn.name, plan::kernel_kind_name(kn.kind));
    if (prm.bf16 && plan::is_conv_kind(kn.kind))
      EXPECT_EQ(ki.impl == "conv_gemm_bf16", all[prm.spec].bf16) << what << " ran " << ki.impl;
    if (plan::is_conv_kind(kn.kind))
      EXPECT_EQ(ki.impl == "conv_winograd", all[prm.spec].winograd && !(prm.bf16 && all[prm.spec].bf16)) << what << " ran " << ki.impl;
    if (ki.impl != "reference") continue;
    ++fallbacks;
    bool expected = false;
    for (size_t f = 0; f < seen.size(); ++f) {
      const auto& ef = all[prm.spec].fallbacks[f];
      if (ef.when(prm) && ki.fallback.find(ef.reason) != std::string::npos) expected = seen[f] = true;
    }
    EXPECT_TRUE(expected) << what << " ran the reference fallback instead of a fast path: " << ki.fallback;
  }
  for (size_t f = 0; f < seen.size(); ++f)
    if (all[prm.spec].fallbacks[f].when(prm))
      EXPECT_TRUE(seen[f]) << "expected a reference fallback (" << all[prm.spec].fallbacks[f].reason << ") that did not happen";
  // The engine reports the same count (its segment is the one asked above, prepared the same way).
  EXPECT_NE(engine->describe().find(fmt::format("({} on the reference fallback", fallbacks)), std::string::npos) << engine->describe();
  ASSERT_EQ(got.size(), want.data.size());
  double d = 0, m = 1e-30;
  size_t worst = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_TRUE(std::isfinite(got[i])) << "element " << i;
    const double e = std::fabs(double(got[i]) - want.data[i]);
    if (e > d) { d = e; worst = i; }
    m = std::max(m, double(std::fabs(want.data[i])));
  }
  const double bound = prm.bf16 ? 3e-2 : prm.fp16 ? 1e-2 : 1e-4;
  EXPECT_LE(d / m, bound) << "worst element " << worst << ": got " << got[worst] << ", reference " << want.data[worst] << "; "
                          << engine->describe();
}

INSTANTIATE_TEST_SUITE_P(All, CpuKernel, ::testing::ValuesIn(params()), param_name);

// A plan compiled with precision bf16 asks for the BF16 dot products itself (no engine option): the
// hidden conv runs them where the CPU has avx512_bf16, the conv writing the graph output is an FP32
// island ("logits conv") and keeps the FP32 kernel; the result stays within the BF16 bound.
TEST(CpuKernelTable, Bf16PlanRunsBf16DotsOutsideItsIslands) {
  Builder b;
  const auto x = b.in({1, 40, 9, 13});
  const auto h = b.n.g.add_node(OpType::FusedConv, "hidden", {x, b.w({48, 40, 3, 3}), b.w({48})}, conv_attrs(3, 1, 1, "relu"));
  b.n.g.add_output(b.n.g.add_node(OpType::FusedConv, "logits", {h, b.w({1, 48, 1, 1}), b.w({1})}, conv_attrs(1, 1, 1, "none")));
  ir::verify(b.n.g);
  compiler::CompileOptions co;
  co.bf16 = true;
  co.layout = compiler::LayoutPolicy::Plain;
  co.disable_passes = testing_cpu::passes_but_dead_code();
  auto plan = compiler::compile(b.n.g, co).plan;
  ASSERT_TRUE(plan.bf16);
  rt::BackendOptions bo;
  bo.threads = 2;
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
  // Numerics: against the reference executor of the two nodes.
  const Tensor& xin = b.n.feeds.at(x);
  std::vector<const Tensor*> ins1{&xin, &b.n.g.weights.at(b.n.g.nodes[0].inputs[1]), &b.n.g.weights.at(b.n.g.nodes[0].inputs[2])};
  const Tensor mid = ref::run_node(b.n.g.nodes[0], ins1).at(0);
  std::vector<const Tensor*> ins2{&mid, &b.n.g.weights.at(b.n.g.nodes[1].inputs[1]), &b.n.g.weights.at(b.n.g.nodes[1].inputs[2])};
  const Tensor want = ref::run_node(b.n.g.nodes[1], ins2).at(0);
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = 2;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(plan), eo);
  EXPECT_EQ(engine->describe().find("+bf16") != std::string::npos, dots) << engine->describe();
  auto ctx = engine->create_context();
  ctx->set_input(x, rt::ConstTensorView(xin));
  ctx->run();
  const auto got = ctx->output(b.n.g.outputs[0]);
  ASSERT_EQ(got.size(), want.data.size());
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < got.size(); ++i) {
    d = std::max(d, std::fabs(double(got[i]) - want.data[i]));
    m = std::max(m, double(std::fabs(want.data[i])));
  }
  EXPECT_LE(d / m, 3e-2);
}

TEST(CpuKernelTable, EveryKindHasARow) {
  // runtime/cpu/src/ops/table.cpp static_asserts one row per kind; this checks the harness covers
  // every kind that a one-node graph can produce (Copy/Reorder come from layout and precision changes).
  std::set<plan::KernelKind> seen;
  for (const auto& s : specs()) {
    OneNode one = s.build();
    compiler::CompileOptions co;
    co.concat_elimination = false;
    co.layout = compiler::LayoutPolicy::Plain;
    co.disable_passes = testing_cpu::passes_but_dead_code();
    for (auto layout : {compiler::LayoutPolicy::Plain, compiler::LayoutPolicy::Packed})
      for (bool fp16 : {false, true}) {
        co.fp16 = fp16;
        co.layout = layout;
        for (const auto& k : compiler::compile(one.g, co).plan.kernels) seen.insert(k.kind);
      }
  }
  std::string missing;
  for (int k = 0; k < int(plan::KernelKind::kCount); ++k)
    if (!seen.count(plan::KernelKind(k)) && plan::KernelKind(k) != plan::KernelKind::Copy)
      missing += std::string(" ") + plan::kernel_kind_name(plan::KernelKind(k));
  EXPECT_TRUE(missing.empty()) << "kernel kinds the harness never runs:" << missing;
}

}  // namespace
}  // namespace vilrt
