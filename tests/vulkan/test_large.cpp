// Generic kernels beyond the device limits a CPU implementation has (lavapipe: 65,535 workgroups per
// grid dimension, an invocation ended silently after 65,535 loop iterations), against ref::run_node
// in every variant and layout (check_node): the unfused attention of LiteViLNet at 384x1248 (q 1xC
// against K / V of C x 119,808 positions: scores, softmax, weighted sum with K = 119,808), softmax
// rows beyond a grid dimension, 1xN means over >= 200,000 elements and a plane of 4.2M pixels,
// element-wise ops over more than 65,535 x local-size elements (tiled grids).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "harness.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vktest {
namespace {

using ir::Node;
using ir::OpType;

Node op(OpType t, ir::Attrs a = {}) {
  Node n;
  n.name = ir::op_name(t);
  n.op = t;
  n.attrs = std::move(a);
  return n;
}

constexpr int64_t kPositions = 119808;  // 192 x 624: LiteViLNet's attention at 384x1248

// The device limit these sizes must exceed (probed, never assumed).
void expect_beyond_grid(int64_t groups, int dim) {
  ASSERT_TRUE(device());
  EXPECT_GT(groups, int64_t(device()->caps().max_workgroup_count[size_t(dim)])) << "the case no longer exceeds the device's grid";
}

TEST(VulkanLarge, AttentionMatMulsOver119808Positions) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  const int64_t C = 24;
  // scores = q [1, 1, C] x K [1, C, N]: one invocation per position
  check_node({op(OpType::MatMul), {rnd({1, 1, C}, 1), rnd({1, C, kPositions}, 2)}}, "MatMul q x K, N = 119808");
  // out = attn [1, 1, N] x V^T [1, N, C]: K = 119,808 > 65,535 loop iterations, split into partial sums
  static_assert(kPositions > vk::kMaxInvocationLoop);
  check_node({op(OpType::MatMul), {rnd({1, 1, kPositions}, 3, 0.f, 1e-4f), rnd({1, kPositions, C}, 4)}}, "MatMul attn x V, K = 119808");
  // and a batched one with a broadcast operand and K just above the split point
  check_node({op(OpType::MatMul), {rnd({3, 2, 40000}, 5), rnd({1, 40000, 5}, 6)}}, "MatMul batch 3, K = 40000, broadcast B");
}

TEST(VulkanLarge, SoftmaxOver119808PositionsAndRowsBeyondTheGrid) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  check_node({op(OpType::Softmax, {{"axis", int64_t(-1)}}), {rnd({1, 1, kPositions}, 10, -4.f, 4.f)}}, "Softmax N = 119808");
  // one workgroup per row: 66,000 rows > 65,535 workgroups in a grid dimension
  expect_beyond_grid(66000, 1);
  check_node({op(OpType::Softmax, {{"axis", int64_t(-1)}}), {rnd({66000, 2}, 11, -2.f, 2.f)}}, "Softmax 66000 rows of 2");
  // axis 1 of [1, N, 2]: 2 rows strided by 2, each of N
  check_node({op(OpType::Softmax, {{"axis", int64_t(1)}}), {rnd({1, kPositions, 2}, 12, -3.f, 3.f)}}, "Softmax axis 1 of [1, 119808, 2]");
}

TEST(VulkanLarge, MeansOver200000ElementsAndHugePlanes) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  check_node({op(OpType::ReduceMean, {{"axes", std::vector<int64_t>{3}}, {"keepdims", int64_t(1)}}), {rnd({1, 1, 1, 200003}, 20)}},
             "ReduceMean 1x200003");
  check_node({op(OpType::GlobalAveragePool), {rnd({1, 1, 1, 200003}, 21)}}, "GlobalAveragePool 1x200003");
  // keepdims = 0 (x.mean(dim=(2, 3)) as exporters write it): the same elements as keepdims = 1
  check_node({op(OpType::ReduceMean, {{"axes", std::vector<int64_t>{2, 3}}, {"keepdims", int64_t(0)}}), {rnd({1, 13, 7, 9}, 23)}},
             "ReduceMean over h, w keepdims=0");
  // 4.2M pixels: more than 64 x 65,535 for one workgroup of the storage-buffer mean (two passes there)
  check_node({op(OpType::GlobalAveragePool), {rnd({1, 1, 2048, 2053}, 22)}}, "GlobalAveragePool 2048x2053");
}

TEST(VulkanLarge, EltwiseBeyondTheGrid) {
  if (!device()) GTEST_SKIP() << "no Vulkan device";
  // [1, 1, 70000, 61]: 4.27M elements > 65,535 x 64; rows (70,000) beyond a grid dimension for the
  // storage-buffer shader, texels (4.27M / 8 per workgroup) beyond it for the texel shader
  expect_beyond_grid(70000, 1);
  check_node({op(OpType::Sigmoid), {rnd({1, 1, 70000, 61}, 30, -4.f, 4.f)}}, "Sigmoid 1x1x70000x61");
  // 66,000 x 1 x 1 x 3 + a broadcast row: n * c beyond a grid dimension
  check_node({op(OpType::Add), {rnd({66000, 1, 1, 3}, 33), rnd({1, 1, 1, 3}, 34)}}, "Add 66000x1x1x3 + 1x1x1x3");
}

TEST(VulkanLarge, TileGridSplitsEveryDimensionAndKeepsTheRuntimeZero) {
  vk::Dispatch d;
  d.label = "t";
  d.groups = {10, 7, 3};
  std::vector<vk::Dispatch> ds{d};
  vk::tile_grid(ds, {4, 7, 2});
  ASSERT_EQ(ds.size(), 3u * 1u * 2u);
  uint64_t total = 0;
  for (const auto& t : ds) {
    total += uint64_t(t.groups[0]) * t.groups[1] * t.groups[2];
    for (int i = 0; i < 3; ++i) EXPECT_LE(t.groups[size_t(i)], (std::array<uint32_t, 3>{4, 7, 2})[size_t(i)]);
    EXPECT_EQ(t.params.i[shaders::kPiZero][3], 0);
  }
  EXPECT_EQ(total, 10u * 7u * 3u);
  EXPECT_EQ(ds[2].params.i[shaders::kPiGroupBase][0], 8);  // x tiles 0, 4, 8
  EXPECT_EQ(ds[5].params.i[shaders::kPiGroupBase][2], 2);
  const auto again = ds;
  vk::tile_grid(ds, {4, 7, 2});
  EXPECT_EQ(ds.size(), again.size());
}

}  // namespace
}  // namespace vilrt::vktest
