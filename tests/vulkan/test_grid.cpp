// vk::tile_grid: a grid beyond the device's workgroup count per dimension is split into dispatches
// that each fit, cover every workgroup once and carry their group base (the shaders add it). The
// kernels over such grids against the reference are in the conformance table (tests/conformance,
// cases_large.cpp).
#include <gtest/gtest.h>

#include <array>

#include "vilrt/vulkan/kernels.h"

namespace vilrt::vktest {
namespace {

TEST(VulkanGrid, TileGridSplitsEveryDimensionAndKeepsTheRuntimeZero) {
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
