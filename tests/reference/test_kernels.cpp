// Reference kernels against hand-computed small cases (odd sizes, strides, padding, groups,
// dilation, broadcasting). Expected values are worked out by hand in the comments.
#include <gtest/gtest.h>

#include <cmath>

#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

using namespace vilrt;
using namespace vilrt::ir;

namespace {

Tensor T(Shape s, std::vector<float> v) { return Tensor(std::move(s), std::move(v)); }

Tensor arange(Shape s, float start = 1.f) {
  Tensor t(std::move(s));
  for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = start + float(i);
  return t;
}

Tensor run1(OpType op, std::vector<const Tensor*> in, Attrs a = {}) {
  Node n;
  n.name = "t";
  n.op = op;
  n.attrs = std::move(a);
  n.inputs.resize(in.size(), "i");
  n.outputs = {"o"};
  return ref::run_node(n, in).at(0);
}

void expect_near(const Tensor& t, const Shape& s, const std::vector<float>& v, float tol = 1e-5f) {
  ASSERT_EQ(t.shape, s);
  ASSERT_EQ(t.data.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_NEAR(t.data[i], v[i], tol) << "element " << i;
}

using I = std::vector<int64_t>;

}  // namespace

TEST(RefConv, Plain2x2) {
  // x = [[1,2,3],[4,5,6],[7,8,9]], w = [[1,0],[0,-1]]: y[i][j] = x[i][j] - x[i+1][j+1] = -4.
  Tensor x = arange({1, 1, 3, 3}), w = T({1, 1, 2, 2}, {1, 0, 0, -1});
  expect_near(run1(OpType::Conv, {&x, &w}), {1, 1, 2, 2}, {-4, -4, -4, -4});
}

TEST(RefConv, StridePaddingBias) {
  // 3x3 of ones kernel, pad 1, stride 2 over arange 3x3 (+bias 10):
  // (0,0): 1+2+4+5=12; (0,1): 2+3+5+6=16; (1,0): 4+5+7+8=24; (1,1): 5+6+8+9=28.
  Tensor x = arange({1, 1, 3, 3}), w({1, 1, 3, 3}, 1.f), b = T({1}, {10});
  expect_near(run1(OpType::Conv, {&x, &w, &b}, {{"strides", I{2, 2}}, {"pads", I{1, 1, 1, 1}}}), {1, 1, 2, 2},
              {22, 26, 34, 38});
}

TEST(RefConv, AsymmetricPadsOddWidth) {
  // 1x5 input [1..5], kernel [1,1,1] along W, pads (h:0,0; w: 2 begin, 0 end) -> width 5:
  // [0+0+1, 0+1+2, 1+2+3, 2+3+4, 3+4+5] = [1,3,6,9,12].
  Tensor x = arange({1, 1, 1, 5}), w({1, 1, 1, 3}, 1.f);
  expect_near(run1(OpType::Conv, {&x, &w}, {{"pads", I{0, 2, 0, 0}}}), {1, 1, 1, 5}, {1, 3, 6, 9, 12});
}

TEST(RefConv, DepthwiseGroups) {
  // 2 channels, group 2, 1x1 kernels [2] and [-1]: channel-wise scaling.
  Tensor x = arange({1, 2, 1, 3}), w = T({2, 1, 1, 1}, {2, -1});
  expect_near(run1(OpType::Conv, {&x, &w}, {{"group", int64_t(2)}}), {1, 2, 1, 3}, {2, 4, 6, -4, -5, -6});
}

TEST(RefConv, GroupedTwoInputsPerGroup) {
  // 4 in, 2 out, group 2: out0 = in0 + in1, out1 = in2 - in3 (1x1 kernels), one pixel.
  Tensor x = T({1, 4, 1, 1}, {1, 2, 3, 5}), w = T({2, 2, 1, 1}, {1, 1, 1, -1});
  expect_near(run1(OpType::Conv, {&x, &w}, {{"group", int64_t(2)}}), {1, 2, 1, 1}, {3, -2});
}

TEST(RefConv, Dilation) {
  // 1x5 [1..5], kernel [1,1] dilation 2: y[j] = x[j] + x[j+2] = [4, 6, 8].
  Tensor x = arange({1, 1, 1, 5}), w({1, 1, 1, 2}, 1.f);
  expect_near(run1(OpType::Conv, {&x, &w}, {{"dilations", I{1, 2}}}), {1, 1, 1, 3}, {4, 6, 8});
}

TEST(RefConv, OneDimensional) {
  // ECA's Conv1d: [1,1,5] input, k=3 weights [1,2,3], pad 1:
  // y0 = 0*1+1*2+2*3 = 8; y1 = 1+4+9 = 14; y2 = 2+6+12 = 20; y3 = 3+8+15 = 26; y4 = 4+10+0 = 14.
  Tensor x = arange({1, 1, 5}), w = T({1, 1, 3}, {1, 2, 3});
  expect_near(run1(OpType::Conv, {&x, &w}, {{"pads", I{1, 1}}, {"strides", I{1}}, {"dilations", I{1}}}), {1, 1, 5},
              {8, 14, 20, 26, 14});
}

TEST(RefConv, RejectsChannelMismatch) {
  Tensor x({1, 3, 4, 4}), w({2, 2, 1, 1});
  EXPECT_THROW(run1(OpType::Conv, {&x, &w}), Error);
}

TEST(RefBatchNorm, PerChannel) {
  // y = (x - mean)/sqrt(var + eps) * g + b, channel 0: (1-1)/2*3+1 = 1, (5-1)/2*3+1 = 7;
  // channel 1: (2-0)/1*1+0 = 2, (4-0)*1 = 4. (eps = 0)
  Tensor x = T({1, 2, 1, 2}, {1, 5, 2, 4}), g = T({2}, {3, 1}), b = T({2}, {1, 0}), m = T({2}, {1, 0}),
         v = T({2}, {4, 1});
  expect_near(run1(OpType::BatchNorm, {&x, &g, &b, &m, &v}, {{"epsilon", 0.f}}), {1, 2, 1, 2}, {1, 7, 2, 4});
}

TEST(RefUnary, Activations) {
  Tensor x = T({5}, {-4, -1, 0, 1, 4});
  expect_near(run1(OpType::Relu, {&x}), {5}, {0, 0, 0, 1, 4});
  // hardswish(x) = x * clamp(x/6 + 1/2, 0, 1): -1 -> -1/3, 1 -> 2/3, 4 -> 4.
  expect_near(run1(OpType::HardSwish, {&x}), {5}, {0, -1.f / 3, 0, 2.f / 3, 4});
  // hardsigmoid with PyTorch's alpha 1/6, beta 1/2.
  expect_near(run1(OpType::HardSigmoid, {&x}, {{"alpha", 1.f / 6}, {"beta", 0.5f}}), {5}, {0, 1.f / 3, 0.5f, 2.f / 3, 1});
  // ONNX default alpha 0.2: -1 -> 0.3, 1 -> 0.7.
  expect_near(run1(OpType::HardSigmoid, {&x}), {5}, {0, 0.3f, 0.5f, 0.7f, 1});
  // sigmoid(1) = 0.7310586, sigmoid(4) = 0.9820138.
  expect_near(run1(OpType::Sigmoid, {&x}), {5}, {0.0179862f, 0.2689414f, 0.5f, 0.7310586f, 0.9820138f});
  // gelu(1) = 0.5 (1 + erf(1/sqrt2)) = 0.8413447; gelu(-1) = -0.1586553.
  expect_near(run1(OpType::Gelu, {&x}), {5}, {-1.2668e-4f, -0.1586553f, 0, 0.8413447f, 3.9998733f});
  expect_near(run1(OpType::Erf, {&x}), {5}, {-1.f, -0.8427008f, 0, 0.8427008f, 1.f});
  Tensor p = T({3}, {0, 4, 9});
  expect_near(run1(OpType::Sqrt, {&p}), {3}, {0, 2, 3});
}

TEST(RefBinary, Broadcasting) {
  // [2,1] op [1,3]: a = [[1],[2]], b = [[10,20,30]].
  Tensor a = T({2, 1}, {1, 2}), b = T({1, 3}, {10, 20, 30});
  expect_near(run1(OpType::Add, {&a, &b}), {2, 3}, {11, 21, 31, 12, 22, 32});
  expect_near(run1(OpType::Sub, {&a, &b}), {2, 3}, {-9, -19, -29, -8, -18, -28});
  expect_near(run1(OpType::Mul, {&a, &b}), {2, 3}, {10, 20, 30, 20, 40, 60});
  expect_near(run1(OpType::Div, {&b, &a}), {2, 3}, {10, 20, 30, 5, 10, 15});
  Tensor e = T({1}, {2});
  expect_near(run1(OpType::Pow, {&a, &e}), {2, 1}, {1, 4});
  // Rank-4 feature map times per-channel [1,C,1,1] scale.
  Tensor f = arange({1, 2, 1, 2}), s = T({1, 2, 1, 1}, {2, -1});
  expect_near(run1(OpType::Mul, {&f, &s}), {1, 2, 1, 2}, {2, 4, -3, -4});
}

TEST(RefReduce, GlobalPoolAndMean) {
  // arange 1x2x2x3: channel 0 = 1..6 (mean 3.5), channel 1 = 7..12 (mean 9.5).
  Tensor x = arange({1, 2, 2, 3});
  expect_near(run1(OpType::GlobalAveragePool, {&x}), {1, 2, 1, 1}, {3.5f, 9.5f});
  // mean over W (axis 3): rows [1,2,3]->2, [4,5,6]->5, [7,8,9]->8, [10,11,12]->11.
  expect_near(run1(OpType::ReduceMean, {&x}, {{"axes", I{3}}, {"keepdims", int64_t(1)}}), {1, 2, 2, 1}, {2, 5, 8, 11});
  // mean over H (axis 2), keepdims 0: channel 0 -> [2.5,3.5,4.5], channel 1 -> [8.5,9.5,10.5].
  expect_near(run1(OpType::ReduceMean, {&x}, {{"axes", I{-2}}, {"keepdims", int64_t(0)}}), {1, 2, 3},
              {2.5f, 3.5f, 4.5f, 8.5f, 9.5f, 10.5f});
}

TEST(RefMatMul, BatchedBroadcast) {
  // a: [2,1,2] = [[1,2]], [[3,4]]; b: [2,1] = [[1],[1]] broadcast over the batch -> [[3]], [[7]].
  Tensor a = arange({2, 1, 2}), b = T({2, 1}, {1, 1});
  expect_near(run1(OpType::MatMul, {&a, &b}), {2, 1, 1}, {3, 7});
  // 2x3 @ 3x2.
  Tensor c = arange({2, 3}), d = T({3, 2}, {1, 0, 0, 1, 1, 1});
  expect_near(run1(OpType::MatMul, {&c, &d}), {2, 2}, {4, 5, 10, 11});
}

TEST(RefGemm, TransBAndBias) {
  // y = A B^T + C: A = [[1,2]], B = [[1,1],[2,-1],[0,3]] (3x2), C = [1,1,1] -> [3+1, 0+1, 6+1].
  Tensor a = T({1, 2}, {1, 2}), b = T({3, 2}, {1, 1, 2, -1, 0, 3}), c = T({3}, {1, 1, 1});
  expect_near(run1(OpType::Gemm, {&a, &b, &c}, {{"transB", int64_t(1)}}), {1, 3}, {4, 1, 7});
  // alpha 2, beta 0.5, transA: A^T with A = [[1],[2]].
  Tensor at = T({2, 1}, {1, 2});
  expect_near(run1(OpType::Gemm, {&at, &b, &c}, {{"transA", int64_t(1)}, {"transB", int64_t(1)}, {"alpha", 2.f}, {"beta", 0.5f}}),
              {1, 3}, {6.5f, 0.5f, 12.5f});
}

TEST(RefSoftmax, LastAxisAndMiddleAxis) {
  // softmax([1,2,3]) = e^k / (e + e^2 + e^3) = [0.0900306, 0.2447285, 0.6652410].
  Tensor x = T({1, 3}, {1, 2, 3});
  expect_near(run1(OpType::Softmax, {&x}), {1, 3}, {0.0900306f, 0.2447285f, 0.6652410f});
  // axis 1 of [1,2,2]: pairs (0, ln3) -> [0.25, 0.75] per column.
  Tensor y = T({1, 2, 2}, {0, 0, std::log(3.f), std::log(3.f)});
  expect_near(run1(OpType::Softmax, {&y}, {{"axis", int64_t(1)}}), {1, 2, 2}, {0.25f, 0.25f, 0.75f, 0.75f});
  // Large logits do not overflow.
  Tensor z = T({2}, {1000, 1000});
  expect_near(run1(OpType::Softmax, {&z}), {2}, {0.5f, 0.5f});
}

TEST(RefLayerNorm, AffineAndPlain) {
  // [1,2,3,4]: mean 2.5, var 1.25, (x - 2.5)/sqrt(1.25) = [-1.3416408, -0.4472136, 0.4472136, 1.3416408].
  Tensor x = T({1, 4}, {1, 2, 3, 4}), g = T({4}, {1, 2, 1, 1}), b = T({4}, {0, 0, 1, 0});
  expect_near(run1(OpType::LayerNorm, {&x}, {{"epsilon", 0.f}}), {1, 4}, {-1.3416408f, -0.4472136f, 0.4472136f, 1.3416408f});
  expect_near(run1(OpType::LayerNorm, {&x, &g, &b}, {{"epsilon", 0.f}}), {1, 4}, {-1.3416408f, -0.8944272f, 1.4472136f, 1.3416408f});
}

TEST(RefData, ConcatReshapeTransposeFlatten) {
  Tensor a = arange({1, 1, 2}), b = arange({1, 2, 2}, 10);
  expect_near(run1(OpType::Concat, {&a, &b}, {{"axis", int64_t(1)}}), {1, 3, 2}, {1, 2, 10, 11, 12, 13});
  Tensor c = arange({2, 3});
  expect_near(run1(OpType::Reshape, {&c}, {{"shape", I{3, -1}}}), {3, 2}, {1, 2, 3, 4, 5, 6});
  expect_near(run1(OpType::Reshape, {&c}, {{"shape", I{0, 3, 1}}}), {2, 3, 1}, {1, 2, 3, 4, 5, 6});
  expect_near(run1(OpType::Transpose, {&c}, {{"perm", I{1, 0}}}), {3, 2}, {1, 4, 2, 5, 3, 6});
  Tensor d = arange({2, 1, 3});
  expect_near(run1(OpType::Transpose, {&d}, {{"perm", I{2, 0, 1}}}), {3, 2, 1}, {1, 4, 2, 5, 3, 6});
  Tensor e = arange({2, 2, 2});
  expect_near(run1(OpType::Flatten, {&e}), {2, 4}, {1, 2, 3, 4, 5, 6, 7, 8});
}

TEST(RefData, Slice) {
  Tensor x = arange({1, 5});
  expect_near(run1(OpType::Slice, {&x}, {{"starts", I{1}}, {"ends", I{4}}, {"axes", I{1}}}), {1, 3}, {2, 3, 4});
  // Negative indices, ends past the end are clamped.
  expect_near(run1(OpType::Slice, {&x}, {{"starts", I{-2}}, {"ends", I{100}}, {"axes", I{-1}}}), {1, 2}, {4, 5});
  // Step 2 and negative step.
  expect_near(run1(OpType::Slice, {&x}, {{"starts", I{0}}, {"ends", I{5}}, {"axes", I{1}}, {"steps", I{2}}}), {1, 3}, {1, 3, 5});
  expect_near(run1(OpType::Slice, {&x}, {{"starts", I{-1}}, {"ends", I{-100}}, {"axes", I{1}}, {"steps", I{-1}}}), {1, 5},
              {5, 4, 3, 2, 1});
}

TEST(RefResize, BilinearHalfPixel) {
  // 1x2 -> 1x4 along W, half_pixel: src = (j + 0.5)/2 - 0.5 = [-0.25, 0.25, 0.75, 1.25], clamped to
  // [0, 1] -> [0, 0.25, 0.75, 1]: values over [a=0, b=4] -> [0, 1, 3, 4].
  Tensor x = T({1, 1, 1, 2}, {0, 4});
  expect_near(run1(OpType::Resize, {&x}, {{"scales", std::vector<float>{1, 1, 1, 2}}}), {1, 1, 1, 4}, {0, 1, 3, 4});
  // 2x2 -> 4x4 centre sample (1,1): src (0.25, 0.25) over [[0,4],[8,12]] = 0.75*0.75*0 + ... = 3.
  Tensor y = T({1, 1, 2, 2}, {0, 4, 8, 12});
  Tensor o = run1(OpType::Resize, {&y}, {{"scales", std::vector<float>{1, 1, 2, 2}}, {"coordinate_transformation_mode", std::string("pytorch_half_pixel")}});
  ASSERT_EQ(o.shape, (Shape{1, 1, 4, 4}));
  EXPECT_NEAR(o.data[1 * 4 + 1], 0.75f * 0.75f * 0 + 0.75f * 0.25f * 4 + 0.25f * 0.75f * 8 + 0.25f * 0.25f * 12, 1e-6f);
  EXPECT_NEAR(o.data[0], 0.f, 1e-6f);
  EXPECT_NEAR(o.data[15], 12.f, 1e-6f);
}

TEST(RefResize, AlignCornersAndNearest) {
  // align_corners 1x3 -> 1x5: src = j * 2/4 = [0, .5, 1, 1.5, 2] over [0, 2, 6] -> [0, 1, 2, 4, 6].
  Tensor x = T({1, 1, 1, 3}, {0, 2, 6});
  expect_near(run1(OpType::Resize, {&x}, {{"sizes", I{1, 1, 1, 5}}, {"coordinate_transformation_mode", std::string("align_corners")}}),
              {1, 1, 1, 5}, {0, 1, 2, 4, 6});
  // nearest, asymmetric, floor (PyTorch 'nearest'): 1x3 -> 1x6: src floor(j/2) = [0,0,1,1,2,2].
  expect_near(run1(OpType::Resize, {&x}, {{"scales", std::vector<float>{1, 1, 1, 2}}, {"mode", std::string("nearest")},
                                          {"coordinate_transformation_mode", std::string("asymmetric")}, {"nearest_mode", std::string("floor")}}),
              {1, 1, 1, 6}, {0, 0, 2, 2, 6, 6});
}

TEST(RefTable, EveryOpHasAKernel) {
  for (size_t i = 0; i < size_t(OpType::kCount); ++i) EXPECT_TRUE(ref::has_kernel(OpType(i))) << op_name(OpType(i));
}
