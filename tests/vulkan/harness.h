// tests/vulkan/harness.h — the generic accuracy harness: build an ir::Node, fill seeded inputs, run
// it with ref::run_node (the truth) and on the Vulkan device (NodeRunner), compare with a stated
// tolerance. The device is shared by the suite, created with the validation layer on; every test
// checks that no validation message appeared.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vilrt/ir/graph.h"
#include "vilrt/tensor.h"
#include "vilrt/vulkan/device.h"

namespace vilrt::vktest {

// The suite's device (validation on), or nullptr when this machine has no Vulkan device.
std::shared_ptr<vk::Device> device();
// The same device with the texel families turned off (DeviceOptions::texel_buffers = false), so
// the storage-buffer shaders of NC4HW4 kernels stay covered; nullptr without a device.
std::shared_ptr<vk::Device> device_without_texels();

struct Tolerance {
  double f32 = 1e-4;   // max |a - b| / max(|ref|_inf, 1e-6): normwise relative
  double f16s = 4e-3;  // FP16 storage, FP32 math
  double f16a = 2e-2;  // FP16 storage and arithmetic
};

struct Case {
  ir::Node node;
  std::vector<Tensor> inputs;        // empty shape = omitted optional input
  std::vector<bool> is_weight;       // (unused by the runner; documents which inputs are weights)
};

// Normwise relative error max|a-b| / max|ref| (shapes must agree).
double rel_error(const Tensor& got, const Tensor& ref);

// Runs `c` in every precision variant the device supports, plain and NC4HW4 (the latter on both
// devices when they differ) and checks each against the reference;
// returns the worst error per variant via EXPECT failures. `what` names the case in messages.
void check_node(const Case& c, const std::string& what, Tolerance tol = {});

// Seeded tensor helper.
Tensor rnd(const Shape& s, uint64_t seed, float lo = -1.f, float hi = 1.f);

// Validation messages since the suite started must be zero.
void expect_validation_clean();

}  // namespace vilrt::vktest
