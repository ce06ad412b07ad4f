// The non-conv cases of the conformance table at ordinary sizes: element-wise (every activation op,
// broadcasting forms), reductions and normalisation, dense algebra, data movement, the fused
// attention blocks. Channel counts 3, 5, 8, 13, 24, 480 so vector tails are hit.
#include <cmath>

#include <fmt/format.h>

#include "case_table.h"
#include "vilrt/ir/ops.h"

namespace vilrt::conformance {
namespace {

using ir::OpType;
using I = std::vector<int64_t>;

Case unary(OpType op, ir::Attrs a, float lo, float hi, std::string tag = "") {
  return {std::string(ir::op_name(op)) + tag, [=] {
            Builder b;
            return b.done(op, {b.in({1, 13, 7, 11}, lo, hi)}, a);
          }};
}

Case binary(OpType op, Shape sb, std::string tag, Shape sa = {1, 13, 7, 11}) {
  return {std::string(ir::op_name(op)) + "_" + tag, [=] {
            Builder b;
            const auto a = b.in(sa, op == OpType::Pow ? 0.1f : -1.f, 1.f);
            const auto c = b.in(sb, op == OpType::Div ? 0.5f : -1.f, 1.5f);
            return b.done(op, {a, c});
          }};
}

Case one(std::string name, std::function<Built(Builder&)> f) {
  return {std::move(name), [f] {
            Builder b;
            return f(b);
          }};
}

}  // namespace

void add_op_cases(std::vector<Case>& v) {
  // element-wise: every activation of the op table with an op of its own
  for (const auto& a : ir::all_activations()) {
    if (a.act == ir::Activation::None) continue;
    ir::Attrs at;
    std::string tag;
    if (a.select_attr) {
      at[a.select_attr] = std::string(a.select_value);
      if (ir::attr_default(a.op, a.select_attr) != ir::AttrValue(std::string(a.select_value))) tag = std::string("_") + a.select_value;
    }
    if (a.act == ir::Activation::HardSigmoid) at = {{"alpha", 0.25f}, {"beta", 0.4f}};
    const float r = a.act == ir::Activation::Sigmoid ? 12.f : a.op == OpType::Gelu ? 5.f : 3.f;
    Case c = unary(a.op, at, -r, r, tag);
    c.cpu = a.cpu;
    c.vulkan = a.vulkan;
    v.push_back(std::move(c));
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
  v.push_back(binary(OpType::Add, {1, 24, 1, 1}, "chan24", {1, 24, 5, 7}));
  v.push_back(binary(OpType::Sub, {1, 3, 5, 1}, "col3", {1, 3, 5, 7}));
  v.push_back(one("GateBlend_chan", [](Builder& b) {
    return b.done(OpType::GateBlend, {b.in({1, 13, 7, 11}, 0.f, 1.f), b.in({1, 13, 7, 11}), b.in({1, 13, 1, 1})});
  }));
  v.push_back(one("GateBlend_same", [](Builder& b) {
    return b.done(OpType::GateBlend, {b.in({1, 13, 5, 7}, 0.f, 1.f), b.in({1, 13, 5, 7}), b.in({1, 13, 5, 7})});
  }));
  // reductions / normalisation
  // Packed on the CPU: the pooled 1x24x1x1 output is a plain view of NC4HW4 storage, which the
  // whole-plan relayout to plain refuses (runtime/cpu/src/ops/relayout.cpp), so the one-op plan
  // stays packed and its reorder and pool run on the reference.
  const auto cpu_packed = [](const Config& c) { return c.layout == compiler::LayoutPolicy::Packed; };
  Case gap = one("GlobalAveragePool_24_7x11", [](Builder& b) { return b.done(OpType::GlobalAveragePool, {b.in({1, 24, 7, 11})}); });
  gap.fallbacks = {{Target::Cpu, cpu_packed, "NC4HW4 reorder"}, {Target::Cpu, cpu_packed, "has layout nc4hw4"}};
  gap.texel = true;
  v.push_back(gap);
  Case gap13 = one("GlobalAveragePool_13_17x19", [](Builder& b) { return b.done(OpType::GlobalAveragePool, {b.in({1, 13, 17, 19})}); });
  // 13 channels: the CPU backend runs its packed one-op plan on its own kernels (observed when the
  // NC4HW4 sample first reached this case), so no fallback is expected; the output is still checked.
  gap13.texel = true;
  v.push_back(gap13);
  v.push_back(one("ReduceMean_axis3", [](Builder& b) {
    return b.done(OpType::ReduceMean, {b.in({1, 13, 7, 11})}, {{"axes", I{3}}, {"keepdims", int64_t(1)}});
  }));
  v.push_back(one("ReduceMean_axis2", [](Builder& b) {
    return b.done(OpType::ReduceMean, {b.in({1, 13, 7, 37})}, {{"axes", I{2}}, {"keepdims", int64_t(1)}});
  }));
  v.push_back(one("ReduceMean_last_rank2", [](Builder& b) {
    return b.done(OpType::ReduceMean, {b.in({3, 13})}, {{"axes", I{-1}}, {"keepdims", int64_t(1)}});
  }));
  // x.mean(dim=(2, 3)) as exporters write it
  v.push_back(one("ReduceMean_hw_keepdims0", [](Builder& b) {
    return b.done(OpType::ReduceMean, {b.in({1, 13, 7, 9})}, {{"axes", I{2, 3}}, {"keepdims", int64_t(0)}});
  }));
  v.push_back(one("Softmax_1001", [](Builder& b) { return b.done(OpType::Softmax, {b.in({1, 1, 1001}, -4.f, 4.f)}, {{"axis", int64_t(-1)}}); }));
  v.push_back(one("Softmax_axis1", [](Builder& b) { return b.done(OpType::Softmax, {b.in({1, 13, 7}, -4.f, 4.f)}, {{"axis", int64_t(1)}}); }));
  v.push_back(one("LayerNorm_13", [](Builder& b) {
    return b.done(OpType::LayerNorm, {b.in({1, 13}), b.w({13}), b.w({13})}, {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}});
  }));
  v.push_back(one("LayerNorm_480", [](Builder& b) {
    return b.done(OpType::LayerNorm, {b.in({1, 480}), b.w({480}), b.w({480})}, {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}});
  }));
  v.push_back(one("BatchNorm_13", [](Builder& b) {
    return b.done(OpType::BatchNorm, {b.in({1, 13, 7, 11}), b.w({13}), b.w({13}), b.w({13}), b.w({13}, 0.5f, 2.f)}, {{"epsilon", 1e-3f}});
  }));
  // dense algebra
  v.push_back(one("Gemm_transB", [](Builder& b) { return b.done(OpType::Gemm, {b.in({1, 13}), b.w({24, 13}), b.w({24})}, {{"transB", int64_t(1)}}); }));
  v.push_back(one("Gemm_plain_alpha", [](Builder& b) {
    return b.done(OpType::Gemm, {b.in({2, 13}), b.w({13, 9}), b.w({9})}, {{"alpha", 0.5f}, {"beta", 2.f}});
  }));
  v.push_back(one("MatMul_row_by_mat", [](Builder& b) { return b.done(OpType::MatMul, {b.in({1, 1, 13}), b.in({1, 13, 37})}); }));
  v.push_back(one("MatMul_row_by_mat_301", [](Builder& b) { return b.done(OpType::MatMul, {b.in({1, 1, 13}), b.in({1, 13, 301})}); }));
  v.push_back(one("MatMul_mat_by_col", [](Builder& b) { return b.done(OpType::MatMul, {b.in({1, 13, 37}), b.in({1, 37, 1})}); }));
  // The CPU Gemm has no transA form: the reference fallback itself (read_binding -> ref::run_node ->
  // write_binding) is checked against the reference.
  Case gta = one("Gemm_transA", [](Builder& b) { return b.done(OpType::Gemm, {b.in({13, 2}), b.w({13, 9}), b.w({9})}, {{"transA", int64_t(1)}}); });
  gta.fallbacks = {{Target::Cpu, [](const Config&) { return true; }, "transA"}};
  v.push_back(gta);
  // data movement
  // Vulkan NC4HW4: a concat at a channel offset that is not a multiple of 4 (5 here) has no packed
  // shader form; the kernel runs on the CPU. At offset 8 it runs on the device.
  Case cat = one("Concat_axis1_5plus8", [](Builder& b) { return b.done(OpType::Concat, {b.in({1, 5, 7, 11}), b.in({1, 8, 7, 11})}, {{"axis", int64_t(1)}}); });
  cat.fallbacks = {{Target::Vulkan, [](const Config& c) { return c.layout == compiler::LayoutPolicy::Packed; },
                    "channel offset not a multiple of 4"}};
  v.push_back(cat);
  v.push_back(one("Concat_axis1_8plus5", [](Builder& b) { return b.done(OpType::Concat, {b.in({1, 8, 6, 7}), b.in({1, 5, 6, 7})}, {{"axis", int64_t(1)}}); }));
  v.push_back(one("Concat_axis2", [](Builder& b) { return b.done(OpType::Concat, {b.in({1, 3, 7, 1}), b.in({1, 3, 5, 1})}, {{"axis", int64_t(2)}}); }));
  v.push_back(one("Concat_axis2_13", [](Builder& b) { return b.done(OpType::Concat, {b.in({1, 13, 3, 7}), b.in({1, 13, 4, 7})}, {{"axis", int64_t(2)}}); }));
  v.push_back(one("Slice_axis2_step2", [](Builder& b) {
    return b.done(OpType::Slice, {b.in({1, 13, 9, 11})}, {{"starts", I{1}}, {"ends", I{8}}, {"axes", I{2}}, {"steps", I{2}}});
  }));
  v.push_back(one("Slice_axis2", [](Builder& b) {
    return b.done(OpType::Slice, {b.in({1, 13, 11, 5})}, {{"starts", I{2}}, {"ends", I{9}}, {"axes", I{2}}});
  }));
  // a reshape between a graph input and a graph output: a Copy kernel (no view can alias the two)
  v.push_back(one("Flatten_axis1", [](Builder& b) { return b.done(OpType::Flatten, {b.in({1, 13, 7, 11})}, {{"axis", int64_t(1)}}); }));
  v.push_back(one("Reshape_13x77", [](Builder& b) { return b.done(OpType::Reshape, {b.in({1, 13, 7, 11})}, {{"shape", I{1, 13, 77}}}); }));
  v.push_back(one("Transpose_0132", [](Builder& b) { return b.done(OpType::Transpose, {b.in({1, 13, 7, 11})}, {{"perm", I{0, 1, 3, 2}}}); }));
  v.push_back(one("Transpose_021", [](Builder& b) { return b.done(OpType::Transpose, {b.in({1, 13, 24})}, {{"perm", I{0, 2, 1}}}); }));
  for (const char* ct : {"half_pixel", "pytorch_half_pixel", "align_corners", "asymmetric"})
    v.push_back(one(std::string("Resize_linear_x2_") + ct, [ct](Builder& b) {
      return b.done(OpType::Resize, {b.in({1, 13, 6, 13})},
                    {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string(ct)}, {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
    }));
  // widths 37 and 61: whole vectors of the x2 horizontal pass plus a tail at every vector width; width 1: both ends clamp
  for (const std::vector<int64_t>& shp : {std::vector<int64_t>{1, 5, 7, 37}, std::vector<int64_t>{1, 3, 4, 61}, std::vector<int64_t>{1, 3, 5, 1}})
    v.push_back(one("Resize_linear_x2_" + std::to_string(shp[1]) + "x" + std::to_string(shp[2]) + "x" + std::to_string(shp[3]), [shp](Builder& b) {
      return b.done(OpType::Resize, {b.in(shp)},
                    {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string("half_pixel")},
                     {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
    }));
  v.push_back(one("Resize_nearest_x2", [](Builder& b) {
    return b.done(OpType::Resize, {b.in({1, 3, 7, 11})},
                  {{"mode", std::string("nearest")}, {"coordinate_transformation_mode", std::string("asymmetric")},
                   {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
  }));
  // fused attention blocks
  Case se = one("SqueezeExcite_24_s8", [](Builder& b) {
    return b.done(OpType::SqueezeExcite, {b.in({1, 24, 7, 11}), b.w({8, 24, 1, 1}), b.w({8}), b.w({24, 8, 1, 1}), b.w({24})},
                  {{"activation", std::string("relu")}, {"gate", std::string("hardsigmoid")}, {"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  });
  se.texel = true;
  v.push_back(se);
  v.push_back(one("Eca_13_k3", [](Builder& b) { return b.done(OpType::Eca, {b.in({1, 13, 7, 11}), b.w({1, 1, 3})}, {{"pad", int64_t(1)}}); }));
  v.push_back(one("Eca_24_k5", [](Builder& b) { return b.done(OpType::Eca, {b.in({1, 24, 5, 9}), b.w({1, 1, 5})}); }));
  v.push_back(one("Eca_480_k5", [](Builder& b) { return b.done(OpType::Eca, {b.in({1, 480, 3, 5}), b.w({1, 1, 5})}); }));
  v.push_back(one("Eca_8_k3_48x160", [](Builder& b) { return b.done(OpType::Eca, {b.in({1, 8, 48, 160}), b.w({1, 1, 3})}, {{"pad", int64_t(1)}}); }));
  v.push_back(one("CoordAttention_13_m8", [](Builder& b) {
    return b.done(OpType::CoordAttention,
                  {b.in({1, 13, 7, 37}), b.w({8, 13, 1, 1}), b.w({8}), b.w({13, 8, 1, 1}), b.w({13}), b.w({13, 8, 1, 1}), b.w({13})},
                  {{"activation", std::string("hardswish")}});
  }));
  v.push_back(one("GlobalQueryAttention_13_N1001", [](Builder& b) {
    return b.done(OpType::GlobalQueryAttention, {b.in({1, 13}), b.in({1, 13, 7, 143}, -3.f, 3.f), b.in({1, 13, 7, 143})}, {{"scale", 0.3f}});
  }));
  v.push_back(one("GlobalQueryAttention_480_N37", [](Builder& b) {
    return b.done(OpType::GlobalQueryAttention, {b.in({1, 480}), b.in({1, 480, 37}), b.in({1, 480, 37})}, {{"scale", 0.1f}});
  }));
}

}  // namespace vilrt::conformance
