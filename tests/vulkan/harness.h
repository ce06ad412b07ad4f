// tests/vulkan/harness.h — the suite's shared Vulkan devices (created with the validation layer on;
// every test checks that no validation message appeared) and small helpers. Kernel numerics against
// the reference are in the conformance table (tests/conformance), which runs through the compiler.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vilrt/tensor.h"
#include "vilrt/vulkan/device.h"

namespace vilrt::vktest {

// The suite's device (validation on), or nullptr when this machine has no Vulkan device.
std::shared_ptr<vk::Device> device();
// The same device with the texel families turned off (DeviceOptions::texel_buffers = false); nullptr
// without a device.
std::shared_ptr<vk::Device> device_without_texels();

// Normwise relative error max|a-b| / max|ref| (shapes must agree).
double rel_error(const Tensor& got, const Tensor& ref);

// Seeded tensor helper.
Tensor rnd(const Shape& s, uint64_t seed, float lo = -1.f, float hi = 1.f);

// Validation messages since the suite started must be zero.
void expect_validation_clean();

}  // namespace vilrt::vktest
