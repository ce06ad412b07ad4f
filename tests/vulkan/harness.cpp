#include "harness.h"

#include <cmath>

#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"
#include "vilrt/vulkan/node_runner.h"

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

void check_node(const Case& c, const std::string& what, Tolerance tol) {
  auto dev = device();
  if (!dev) GTEST_SKIP() << "no Vulkan device";
  std::vector<const Tensor*> in;
  for (const Tensor& t : c.inputs) in.push_back(t.shape.empty() ? nullptr : &t);
  const Tensor ref = ref::run_node(c.node, in).at(0);
  struct V { shaders::Precision p; double tol; bool ok; };
  const V variants[] = {{shaders::Precision::F32, tol.f32, true},
                        {shaders::Precision::F16Storage, tol.f16s, dev->caps().fp16_storage},
                        {shaders::Precision::F16Arith, tol.f16a, dev->caps().fp16_storage && dev->caps().fp16_arithmetic}};
  for (const V& v : variants) {
    if (!v.ok) continue;
    // FP16 variants are compared with the FP32 reference; their bound covers the input rounding too.
    struct Run { std::shared_ptr<vk::Device> d; plan::Layout lay; const char* dev; };
    std::vector<Run> runs = {{dev, plan::Layout::Plain, "texels"}, {dev, plan::Layout::NC4HW4, "texels"}};
    if (dev->caps().texel_f32) runs.push_back({device_without_texels(), plan::Layout::NC4HW4, "storage buffers only"});
    for (const Run& run : runs) {
      vk::NodeRunner r(run.d, c.node, in, v.p, false, run.lay);
      const Tensor got = r.run();
      const double e = rel_error(got, ref);
      EXPECT_LE(e, v.tol) << what << " variant " << shaders::to_string(v.p) << " layout " << plan::to_string(run.lay)
                          << " (" << run.dev << "): normwise relative error " << e;
    }
  }
  expect_validation_clean();
}

}  // namespace vilrt::vktest
