#include "harness.h"

#include <cmath>

#include "vilrt/error.h"

namespace vilrt::vktest {

std::shared_ptr<vk::Device> device() {
  static std::shared_ptr<vk::Device> dev = [] {
    vk::DeviceOptions o;
    o.validation = true;
    o.require_validation = true;
    try {
      return vk::Device::create(o);
    } catch (const Error& e) {
      std::fprintf(stderr, "no Vulkan device for the tests: %s\n", e.what());
      return std::shared_ptr<vk::Device>();
    }
  }();
  return dev;
}

Tensor rnd(const Shape& s, uint64_t seed, float lo, float hi) {
  Tensor t(s);
  fill_uniform(t, seed, lo, hi);
  return t;
}

std::shared_ptr<vk::Device> device_without_texels() {
  static std::shared_ptr<vk::Device> dev = []() -> std::shared_ptr<vk::Device> {
    if (!device()) return nullptr;
    vk::DeviceOptions o;
    o.validation = true;
    o.require_validation = true;
    o.texel_buffers = false;
    return vk::Device::create(o);
  }();
  return dev;
}

double rel_error(const Tensor& got, const Tensor& ref) {
  if (got.shape != ref.shape) return INFINITY;
  double num = 0, den = 1e-6;
  for (size_t i = 0; i < ref.data.size(); ++i) {
    const double d = std::abs(double(got.data[i]) - double(ref.data[i]));
    if (!(d <= num)) num = std::isnan(d) ? INFINITY : std::max(num, d);
    den = std::max(den, std::abs(double(ref.data[i])));
  }
  return num / den;
}

void expect_validation_clean() {
  for (const auto& dev : {device(), device_without_texels()}) {
    if (!dev) continue;
    const auto v = dev->validation();
    EXPECT_EQ(v.errors, 0u);
    EXPECT_EQ(v.warnings, 0u);
    for (const auto& m : v.messages) ADD_FAILURE() << m;
  }
}

}  // namespace vilrt::vktest
