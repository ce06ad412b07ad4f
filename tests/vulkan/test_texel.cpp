// The texel families (conv4, dw4, pool4, scale4): which kernels the encoders send to them (and
// which stay on the storage-buffer shaders), the weight packings they read, and the epilogue's
// element-load mode for operands that cannot be read as texels. Numerics of every family against
// the reference are in the conformance table (tests/conformance: NC4HW4 runs with texels on use the
// texel families there, and assert it).
#include <gtest/gtest.h>

#include "harness.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vktest {
namespace {

using vk::DTensor;
using vk::WeightPack;

plan::Kernel conv_kernel(plan::KernelKind kind, int k, int s, int g) {
  plan::Kernel kn;
  kn.name = "conv";
  kn.kind = kind;
  kn.has_conv = true;
  kn.conv.groups = g;
  kn.conv.kernel_h = kn.conv.kernel_w = k;
  kn.conv.stride_h = kn.conv.stride_w = s;
  kn.conv.pad_top = kn.conv.pad_left = kn.conv.pad_bottom = kn.conv.pad_right = k / 2;
  return kn;
}

DTensor t(const Shape& s, plan::Layout lay, VkDeviceSize offset = 0) {
  return vk::dense_tensor(VK_NULL_HANDLE, offset, s, plan::DType::F32, lay);
}

struct Encoded {
  std::vector<vk::Dispatch> ds;
  WeightPack pack;
};

// Encodes a conv over x / y (the weight in the packing the encoder asks for), as the backend does.
Encoded encode(const plan::Kernel& kn, const DTensor& x, const DTensor& y, const Shape& wshape, std::vector<std::optional<DTensor>> extra = {}) {
  auto dev = device();
  vk::EncodeEnv env{dev->caps(), [](const Shape& s, plan::DType dt) { return vk::dense_tensor(VK_NULL_HANDLE, 0, s, dt); }};
  vk::KernelArgs a{kn, shaders::Precision::F32, {x, t(wshape, plan::Layout::Plain)}, y};
  for (auto& e : extra) a.in.push_back(e);
  const WeightPack pack = vk::weight_pack(a, 1, dev->caps());
  a.in[1] = t({vk::packed_weight_elements(pack, wshape)}, plan::Layout::Plain);
  return {vk::encode_kernel(a, env), pack};
}

int32_t spec(const vk::Dispatch& d, uint32_t id) {
  for (auto& [k, v] : d.key.spec)
    if (k == id) return v;
  return -1;
}

TEST(VulkanTexel, ConvFamiliesFollowTheLayout) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  if (!dev->caps().texel_f32) GTEST_SKIP() << "device reads no RGBA32F texel buffers";
  using K = plan::KernelKind;
  const auto P = plan::Layout::Plain, Q = plan::Layout::NC4HW4;
  // 3x3, groups 1: conv4 on NC4HW4 (weights ConvTexel), the storage-buffer conv on plain tensors.
  auto e = encode(conv_kernel(K::Conv2d, 3, 1, 1), t({1, 13, 9, 11}, Q), t({1, 24, 9, 11}, Q), {24, 13, 3, 3});
  ASSERT_EQ(e.ds.size(), 1u);
  EXPECT_EQ(e.ds[0].key.family, "conv4");
  EXPECT_EQ(e.pack, WeightPack::ConvTexel);
  EXPECT_EQ(spec(e.ds[0], 15), 0);  // row mode
  e = encode(conv_kernel(K::Conv2d, 3, 1, 1), t({1, 13, 9, 11}, P), t({1, 24, 9, 11}, P), {24, 13, 3, 3});
  EXPECT_EQ(e.ds[0].key.family, "conv");
  EXPECT_EQ(e.pack, WeightPack::Dense);
  // 1x1: conv4 in flat mode; depthwise: dw4 with DwTexel weights.
  e = encode(conv_kernel(K::ConvPointwise, 1, 1, 1), t({1, 40, 7, 9}, Q), t({1, 33, 7, 9}, Q), {33, 40, 1, 1});
  EXPECT_EQ(e.ds[0].key.family, "conv4");
  EXPECT_EQ(spec(e.ds[0], 15), 1);
  e = encode(conv_kernel(K::ConvDepthwise, 5, 2, 24), t({1, 24, 15, 11}, Q), t({1, 24, 8, 6}, Q), {24, 1, 5, 5});
  EXPECT_EQ(e.ds[0].key.family, "dw4");
  EXPECT_EQ(e.pack, WeightPack::DwTexel);
  // Grouped (not depthwise) convs have no texel form.
  e = encode(conv_kernel(K::Conv2d, 3, 1, 4), t({1, 24, 7, 9}, Q), t({1, 24, 7, 9}, Q), {24, 6, 3, 3});
  EXPECT_EQ(e.ds[0].key.family, "conv");
  // An input that does not start on a texel (a concat slice at channel 2 of a plain root would not be
  // NC4HW4; here an NC4HW4 view 8 bytes in) stays on the storage-buffer shader.
  e = encode(conv_kernel(K::Conv2d, 3, 1, 1), t({1, 16, 9, 11}, Q, 8), t({1, 16, 9, 11}, Q), {16, 16, 3, 3});
  EXPECT_EQ(e.ds[0].key.family, "conv");
  // An output whose padding lanes are not its own (a concat slice) with OC % 4 != 0: no whole-texel
  // writes, so the storage-buffer shader; with OC % 4 == 0 the texel family is fine.
  DTensor slice = t({1, 6, 9, 11}, Q);
  slice.owns_padding = false;
  e = encode(conv_kernel(K::Conv2d, 3, 1, 1), t({1, 16, 9, 11}, Q), slice, {6, 16, 3, 3});
  EXPECT_EQ(e.ds[0].key.family, "conv");
  slice = t({1, 8, 9, 11}, Q);
  slice.owns_padding = false;
  e = encode(conv_kernel(K::Conv2d, 3, 1, 1), t({1, 16, 9, 11}, Q), slice, {8, 16, 3, 3});
  EXPECT_EQ(e.ds[0].key.family, "conv4");
}

TEST(VulkanTexel, EpilogueOperandModes) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  if (!dev->caps().texel_f32) GTEST_SKIP() << "device reads no RGBA32F texel buffers";
  const auto Q = plan::Layout::NC4HW4, P = plan::Layout::Plain;
  plan::Kernel kn = conv_kernel(plan::KernelKind::Conv2d, 3, 1, 1);
  // Residual of the output's shape in NC4HW4: texels (mode 2); broadcast over channels or plain:
  // element loads (mode 1).
  auto e = encode(kn, t({1, 16, 9, 11}, Q), t({1, 24, 9, 11}, Q), {24, 16, 3, 3}, {std::nullopt, t({1, 24, 9, 11}, Q)});
  EXPECT_EQ(spec(e.ds[0], 8), 2);
  e = encode(kn, t({1, 16, 9, 11}, Q), t({1, 24, 9, 11}, Q), {24, 16, 3, 3}, {std::nullopt, t({1, 1, 9, 11}, Q)});
  EXPECT_EQ(spec(e.ds[0], 8), 1);
  e = encode(kn, t({1, 16, 9, 11}, Q), t({1, 24, 9, 11}, Q), {24, 16, 3, 3}, {std::nullopt, t({1, 24, 9, 11}, P)});
  EXPECT_EQ(spec(e.ds[0], 8), 1);
}

TEST(VulkanTexel, PoolAndScaleFamilies) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  if (!dev->caps().texel_f32) GTEST_SKIP() << "device reads no RGBA32F texel buffers";
  vk::EncodeEnv env{dev->caps(), [](const Shape& s, plan::DType dt) { return vk::dense_tensor(VK_NULL_HANDLE, 0, s, dt); }};
  plan::Kernel se;
  se.name = "se";
  se.kind = plan::KernelKind::SqueezeExcite;
  const int64_t C = 24, S = 8;
  auto families = [&](plan::Layout lay) {
    vk::KernelArgs a{se, shaders::Precision::F32,
                     {t({1, C, 7, 9}, lay), t({S, C}, plan::Layout::Plain), t({S}, plan::Layout::Plain), t({C, S}, plan::Layout::Plain),
                      t({C}, plan::Layout::Plain)},
                     t({1, C, 7, 9}, lay)};
    std::vector<std::string> f;
    for (const auto& d : vk::encode_kernel(a, env)) f.push_back(d.key.family);
    return f;
  };
  EXPECT_EQ(families(plan::Layout::NC4HW4), (std::vector<std::string>{"pool4", "se", "scale4"}));
  EXPECT_EQ(families(plan::Layout::Plain), (std::vector<std::string>{"reduce", "se", "chanscale"}));
}

TEST(VulkanTexel, WeightPackings) {
  // ConvTexel: texel ((o4 * C4 + c4) * KH + kh) * KW + kw) * 4 + (c % 4), lane o % 4; zero padding.
  const Shape ws{5, 6, 2, 3};  // OC 5 -> 2 quads, C 6 -> 2 quads
  std::vector<float> w(size_t(numel(ws)));
  for (size_t i = 0; i < w.size(); ++i) w[i] = float(i + 1);
  auto at = [&](int64_t o, int64_t c, int64_t h, int64_t x) { return w[size_t(((o * 6 + c) * 2 + h) * 3 + x)]; };
  ASSERT_EQ(vk::packed_weight_elements(WeightPack::ConvTexel, ws), 2 * 2 * 2 * 3 * 16);
  const auto p = vk::pack_weight(WeightPack::ConvTexel, ws, w);
  auto conv_at = [&](int64_t o, int64_t c, int64_t h, int64_t x) {
    const int64_t texel = (((o / 4) * 2 + c / 4) * 2 + h) * 3 * 4 + x * 4 + c % 4;
    return p[size_t(texel * 4 + o % 4)];
  };
  EXPECT_EQ(conv_at(0, 0, 0, 0), at(0, 0, 0, 0));
  EXPECT_EQ(conv_at(4, 5, 1, 2), at(4, 5, 1, 2));
  EXPECT_EQ(conv_at(3, 4, 0, 1), at(3, 4, 0, 1));
  EXPECT_EQ(conv_at(2, 1, 1, 0), at(2, 1, 1, 0));
  double sum = 0, ref = 0;
  for (float v : p) sum += v;
  for (float v : w) ref += v;
  EXPECT_EQ(sum, ref);  // every element once, the rest zero
  // DwTexel: texel (c4 * KH + kh) * KW + kw, lane c % 4.
  const Shape ds{7, 1, 3, 3};
  std::vector<float> d(size_t(numel(ds)));
  for (size_t i = 0; i < d.size(); ++i) d[i] = float(i + 1);
  const auto q = vk::pack_weight(WeightPack::DwTexel, ds, d);
  ASSERT_EQ(q.size(), size_t(2 * 9 * 4));
  EXPECT_EQ(q[size_t(((1 * 3 + 2) * 3 + 1) * 4 + 2)], d[size_t((6 * 3 + 2) * 3 + 1)]);  // c 6, kh 2, kw 1
  EXPECT_EQ(q[size_t(((1 * 3 + 0) * 3 + 0) * 4 + 3)], 0.f);                              // c 7: padding
}

}  // namespace
}  // namespace vilrt::vktest
