// Every shader family against ref::run_node on odd shapes (channels 3, 13, 24, 960; odd spatial
// sizes), in FP32 (<= 1e-4 normwise relative), FP16 storage and FP16 arithmetic where the device
// has them (bounds in harness.h).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "harness.h"

namespace vilrt::vktest {
namespace {

using ir::Node;
using ir::OpType;

Node conv_node(int64_t group, std::vector<int64_t> k, std::vector<int64_t> s, std::vector<int64_t> p,
               std::vector<int64_t> d, const std::string& act = "none") {
  Node n;
  n.name = "conv";
  n.op = OpType::FusedConv;
  n.attrs["group"] = group;
  n.attrs["kernel_shape"] = k;
  n.attrs["strides"] = s;
  n.attrs["pads"] = p;
  n.attrs["dilations"] = d;
  n.attrs["activation"] = act;
  return n;
}

struct ConvSpec {
  int64_t C, OC, H, W, K, S, P, D, G;
  std::string act;
  bool bias, residual, blend;
};

void run_conv(const ConvSpec& s, uint64_t seed) {
  Case c;
  c.node = conv_node(s.G, {s.K, s.K}, {s.S, s.S}, {s.P, s.P, s.P, s.P}, {s.D, s.D}, s.act);
  c.inputs.push_back(rnd({1, s.C, s.H, s.W}, seed));
  c.inputs.push_back(rnd({s.OC, s.C / s.G, s.K, s.K}, seed + 1, -0.5f, 0.5f));
  c.inputs.push_back(s.bias ? rnd({s.OC}, seed + 2) : Tensor());
  const int64_t OH = (s.H + 2 * s.P - s.D * (s.K - 1) - 1) / s.S + 1, OW = (s.W + 2 * s.P - s.D * (s.K - 1) - 1) / s.S + 1;
  if (s.residual || s.blend) c.inputs.push_back(s.residual ? rnd({1, s.OC, OH, OW}, seed + 3) : Tensor());
  if (s.blend) {
    c.inputs.push_back(rnd({1, s.OC, OH, OW}, seed + 4));
    c.inputs.push_back(rnd({1, s.OC, OH, OW}, seed + 5));
  }
  check_node(c, fmt::format("conv C{} OC{} {}x{} k{} s{} p{} d{} g{} {}", s.C, s.OC, s.H, s.W, s.K, s.S, s.P, s.D, s.G, s.act));
}

TEST(VulkanConv, Pointwise) {
  run_conv({13, 24, 7, 9, 1, 1, 0, 1, 1, "none", true, false, false}, 1);
  run_conv({3, 13, 5, 11, 1, 1, 0, 1, 1, "relu", true, true, false}, 2);
  run_conv({960, 24, 3, 5, 1, 1, 0, 1, 1, "hardswish", true, false, false}, 3);
  run_conv({24, 960, 3, 5, 1, 1, 0, 1, 1, "gelu", false, false, false}, 4);
  run_conv({40, 33, 9, 13, 1, 1, 0, 1, 1, "sigmoid", false, false, true}, 5);
}

TEST(VulkanConv, General) {
  run_conv({3, 16, 17, 23, 3, 2, 1, 1, 1, "relu", true, false, false}, 10);    // stem: 3 -> 16, s2
  run_conv({17, 12, 5, 39, 3, 1, 1, 1, 1, "hardsigmoid", true, false, false}, 14);  // padding lanes after an act(0) != 0
  run_conv({13, 24, 9, 11, 3, 1, 2, 2, 1, "hardswish", true, true, false}, 11);  // dilated + residual
  run_conv({24, 24, 7, 9, 3, 1, 1, 1, 4, "none", false, false, false}, 12);      // grouped (4 groups)
  run_conv({16, 13, 10, 13, 5, 1, 2, 1, 1, "gelu", true, false, true}, 13);      // 5x5 + blend
}

TEST(VulkanConv, Depthwise) {
  run_conv({24, 24, 13, 17, 3, 1, 1, 1, 24, "relu", true, false, false}, 20);
  run_conv({13, 13, 14, 19, 3, 2, 1, 1, 13, "hardswish", true, false, false}, 21);
  run_conv({40, 40, 15, 11, 5, 2, 2, 1, 40, "relu", true, true, false}, 22);
  run_conv({128, 128, 12, 39, 7, 1, 3, 1, 128, "gelu", false, false, false}, 23);
}

TEST(VulkanConv, OneDimensional) {  // ECA's Conv1d across channels
  Case c;
  c.node.name = "conv1d";
  c.node.op = OpType::Conv;
  c.node.attrs["kernel_shape"] = std::vector<int64_t>{5};
  c.node.attrs["pads"] = std::vector<int64_t>{2, 2};
  c.inputs = {rnd({1, 1, 480}, 30), rnd({1, 1, 5}, 31)};
  check_node(c, "conv1d k5 over 480");
}

Node op(OpType t, ir::Attrs a = {}) {
  Node n;
  n.name = ir::op_name(t);
  n.op = t;
  n.attrs = std::move(a);
  return n;
}

TEST(VulkanEltwise, UnaryBinaryBlend) {
  for (OpType t : {OpType::Relu, OpType::HardSwish, OpType::HardSigmoid, OpType::Sigmoid, OpType::Gelu, OpType::Erf})
    check_node({op(t), {rnd({1, 13, 7, 9}, 40, -4.f, 4.f)}}, ir::op_name(t));
  check_node({op(OpType::Sqrt), {rnd({1, 13, 7, 9}, 41, 0.1f, 4.f)}}, "Sqrt");
  check_node({op(OpType::Add), {rnd({1, 24, 5, 7}, 42), rnd({1, 24, 1, 1}, 43)}}, "Add broadcast c");
  check_node({op(OpType::Mul), {rnd({1, 13, 5, 7}, 44), rnd({1, 13, 1, 7}, 45)}}, "Mul broadcast w");
  check_node({op(OpType::Sub), {rnd({1, 3, 5, 7}, 46), rnd({1, 3, 5, 1}, 47)}}, "Sub broadcast h");
  check_node({op(OpType::Div), {rnd({1, 3, 5, 7}, 48), rnd({1, 3, 5, 7}, 49, 0.5f, 2.f)}}, "Div");
  check_node({op(OpType::GateBlend), {rnd({1, 13, 5, 7}, 50, 0.f, 1.f), rnd({1, 13, 5, 7}, 51), rnd({1, 13, 5, 7}, 52)}}, "GateBlend");
}

TEST(VulkanData, ConcatSliceTransposeResize) {
  check_node({op(OpType::Concat, {{"axis", int64_t(1)}}), {rnd({1, 8, 6, 7}, 60), rnd({1, 5, 6, 7}, 61)}}, "Concat c (8 + 5)");
  check_node({op(OpType::Concat, {{"axis", int64_t(2)}}), {rnd({1, 13, 3, 7}, 62), rnd({1, 13, 4, 7}, 63)}}, "Concat h");
  check_node({op(OpType::Slice, {{"starts", std::vector<int64_t>{2}}, {"ends", std::vector<int64_t>{9}}, {"axes", std::vector<int64_t>{2}}}),
              {rnd({1, 13, 11, 5}, 64)}},
             "Slice h");
  check_node({op(OpType::Transpose, {{"perm", std::vector<int64_t>{0, 2, 1}}}), {rnd({1, 13, 24}, 65)}}, "Transpose");
  for (const char* ct : {"half_pixel", "align_corners", "asymmetric"})
    check_node({op(OpType::Resize, {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string(ct)},
                                    {"scales", std::vector<float>{1, 1, 2, 2}}}),
                {rnd({1, 13, 6, 13}, 66)}},
               std::string("Resize linear ") + ct);
  check_node({op(OpType::Resize, {{"mode", std::string("nearest")}, {"scales", std::vector<float>{1, 1, 2, 2}}}), {rnd({1, 3, 5, 7}, 67)}},
             "Resize nearest");
  check_node({op(OpType::BatchNorm, {{"epsilon", 1e-3f}}),
              {rnd({1, 13, 5, 7}, 68), rnd({13}, 69), rnd({13}, 70), rnd({13}, 71), rnd({13}, 72, 0.5f, 2.f)}},
             "BatchNorm");
}

TEST(VulkanReduce, PoolsSoftmaxLayerNorm) {
  // A plane of more pixels than CPU implementations run loop iterations per invocation (65,535):
  // the texel pooling goes in two passes there (regression: one pass summed only part of the plane).
  check_node({op(OpType::GlobalAveragePool), {rnd({1, 5, 260, 257}, 90)}}, "GlobalAveragePool over 66,820 pixels");
  check_node({op(OpType::GlobalAveragePool), {rnd({1, 13, 17, 19}, 80)}}, "GAP");
  check_node({op(OpType::ReduceMean, {{"axes", std::vector<int64_t>{3}}, {"keepdims", int64_t(1)}}), {rnd({1, 24, 7, 13}, 81)}},
             "ReduceMean w");
  check_node({op(OpType::ReduceMean, {{"axes", std::vector<int64_t>{2}}, {"keepdims", int64_t(1)}}), {rnd({1, 24, 7, 13}, 82)}},
             "ReduceMean h");
  // softmax over N >= 120,000 positions with logits whose sum of exp exceeds FP16's range
  check_node({op(OpType::Softmax, {{"axis", int64_t(-1)}}), {rnd({1, 1, 120000}, 83, -3.f, 3.f)}}, "Softmax N=120000");
  check_node({op(OpType::LayerNorm, {{"axis", int64_t(-1)}, {"epsilon", 1e-5f}}), {rnd({1, 480}, 84), rnd({480}, 85), rnd({480}, 86)}},
             "LayerNorm 480");
  check_node({op(OpType::Gemm, {{"transB", int64_t(1)}}), {rnd({1, 24}, 87), rnd({13, 24}, 88), rnd({13}, 89)}}, "Gemm transB");
  check_node({op(OpType::MatMul), {rnd({1, 1, 13}, 90), rnd({1, 13, 301}, 91)}}, "MatMul");
}

TEST(VulkanAttention, EcaSeCoordAttention) {
  check_node({op(OpType::Eca), {rnd({1, 24, 9, 13}, 100), rnd({1, 1, 3}, 101)}}, "Eca k3");
  check_node({op(OpType::Eca), {rnd({1, 480, 3, 5}, 102), rnd({1, 1, 5}, 103)}}, "Eca k5 c480");
  check_node({op(OpType::Eca, {{"pad", int64_t(1)}}), {rnd({1, 8, 48, 160}, 109), rnd({1, 1, 3}, 101)}}, "Eca k3 c8 48x160");
  check_node({op(OpType::SqueezeExcite, {{"activation", std::string("relu")}, {"gate", std::string("hardsigmoid")},
                                         {"alpha", 1.f / 6.f}, {"beta", 0.5f}}),
              {rnd({1, 24, 7, 9}, 104), rnd({8, 24, 1, 1}, 105), rnd({8}, 106), rnd({24, 8, 1, 1}, 107), rnd({24}, 108)}},
             "SqueezeExcite 24/8");
  check_node({op(OpType::CoordAttention, {{"activation", std::string("hardswish")}}),
              {rnd({1, 13, 7, 11}, 110), rnd({8, 13, 1, 1}, 111), rnd({8}, 112), rnd({13, 8, 1, 1}, 113), rnd({13}, 114), rnd({13, 8, 1, 1}, 115),
               rnd({13}, 116)}},
             "CoordAttention 13/8");
}

TEST(VulkanAttention, GlobalQueryAttentionLargeN) {
  // N = 240 * 500 = 120,000 positions (rank 4 K / V so the packed layout is exercised too),
  // scores spread enough that sum exp(s - max) is far above 65,504: FP32 reduction required.
  const float scale = 1.f / std::sqrt(8.f);
  check_node({op(OpType::GlobalQueryAttention, {{"scale", scale}}),
              {rnd({1, 8}, 120, -2.f, 2.f), rnd({1, 8, 240, 500}, 121), rnd({1, 8, 240, 500}, 122)}},
             "GQA D8 N120000");
  check_node({op(OpType::GlobalQueryAttention, {{"scale", 0.1f}}), {rnd({1, 480}, 123), rnd({1, 480, 37}, 124), rnd({1, 480, 37}, 125)}},
             "GQA D480 N37");
}

}  // namespace
}  // namespace vilrt::vktest
