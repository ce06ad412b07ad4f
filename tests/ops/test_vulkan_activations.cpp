// Every activation of the op table on the Vulkan backend, against the reference kernels (the
// tests/vulkan harness: every precision variant the device has, plain and NC4HW4, validation
// clean): as a conv epilogue (FusedConv, odd channel counts) and, for activations with an IR op, as
// a standalone element-wise kernel. An activation the table marks unsupported on Vulkan is not run.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "../vulkan/harness.h"
#include "vilrt/ir/ops.h"

namespace vilrt::vktest {
namespace {

using ir::OpType;

TEST(VulkanActivations, EveryActivationMatchesTheReference) {
  if (!device()) GTEST_SKIP() << "no Vulkan device on this machine";
  for (const auto& a : ir::all_activations()) {
    if (!a.vulkan) continue;  // marked unsupported on Vulkan by the op table
    Case c;
    c.node.name = "conv";
    c.node.op = OpType::FusedConv;
    c.node.attrs = {{"group", int64_t(1)}, {"kernel_shape", std::vector<int64_t>{3, 3}}, {"strides", std::vector<int64_t>{1, 1}},
                    {"pads", std::vector<int64_t>{1, 1, 1, 1}}, {"dilations", std::vector<int64_t>{1, 1}},
                    {"activation", std::string(a.name)}, {"alpha", 0.3f}, {"beta", 0.4f}};
    c.inputs = {rnd({1, 13, 7, 9}, 11, -3.f, 3.f), rnd({11, 13, 3, 3}, 12, -0.5f, 0.5f), rnd({11}, 13)};
    check_node(c, fmt::format("FusedConv C13 OC11 activation={}", a.name));
    if (a.act == ir::Activation::None) continue;
    Case u;
    u.node.name = "act";
    u.node.op = a.op;
    if (a.select_attr) u.node.attrs[a.select_attr] = std::string(a.select_value);
    if (a.act == ir::Activation::HardSigmoid) u.node.attrs = {{"alpha", 0.3f}, {"beta", 0.4f}};
    u.inputs = {rnd({1, 13, 5, 7}, 14, -4.f, 4.f)};
    check_node(u, fmt::format("{} ({}) C13", ir::op_name(a.op), a.name));
  }
  expect_validation_clean();
}

}  // namespace
}  // namespace vilrt::vktest
