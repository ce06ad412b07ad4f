#include "builder.h"

#include <cmath>

namespace vilrt::models {

using ir::OpType;

Tensor NetBuilder::init_uniform(const std::string& name, Shape s, float lo, float hi) {
  // Each weight's stream depends only on (seed, name): building order does not matter.
  uint64_t h = 1469598103934665603ull ^ (seed_ * 0x9E3779B97F4A7C15ull);
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  Tensor t(std::move(s));
  fill_uniform(t, h, lo, hi);
  return t;
}

std::pair<std::string, std::string> NetBuilder::conv_weights(const std::string& m, int64_t cin, int64_t cout,
                                                             int64_t k, int64_t groups, bool bias) {
  const int64_t fan_in = cin / groups * k * k;
  // Variance 1.5 / fan_in (as the PyTorch reference's N(0, 1.5/fan_in)), drawn uniformly.
  const float a = float(std::sqrt(3.0 * 1.5 / double(fan_in)));
  std::string w = g_.add_weight(m + ".weight", init_uniform(m + ".weight", {cout, cin / groups, k, k}, -a, a));
  std::string bn;
  if (bias) {
    const float bb = float(1.0 / std::sqrt(double(fan_in)));
    bn = g_.add_weight(m + ".bias", init_uniform(m + ".bias", {cout}, -bb, bb));
  }
  return {w, bn};
}

std::string NetBuilder::conv_apply(const std::string& node, const std::string& x, const std::string& w,
                                   const std::string& b, int64_t k, int64_t stride, int64_t groups, int64_t dilation) {
  std::vector<std::string> ins{x, w};
  if (!b.empty()) ins.push_back(b);
  const int64_t p = (k - 1) / 2 * dilation;
  return g_.add_node(OpType::Conv, node, std::move(ins),
                     {{"strides", std::vector<int64_t>{stride, stride}},
                      {"pads", std::vector<int64_t>{p, p, p, p}},
                      {"dilations", std::vector<int64_t>{dilation, dilation}},
                      {"group", groups}});
}

std::string NetBuilder::conv(const std::string& m, const std::string& x, int64_t cin, int64_t cout, int64_t k,
                             int64_t stride, int64_t groups, bool bias, int64_t dilation) {
  const auto [w, b] = conv_weights(m, cin, cout, k, groups, bias);
  return conv_apply(m, x, w, b, k, stride, groups, dilation);
}

std::string NetBuilder::conv1d(const std::string& m, const std::string& x, int64_t k) {
  const float a = float(std::sqrt(3.0 * 1.5 / double(k)));
  const auto& w = g_.add_weight(m + ".weight", init_uniform(m + ".weight", {1, 1, k}, -a, a));
  const int64_t p = (k - 1) / 2;
  return g_.add_node(OpType::Conv, m, {x, w},
                     {{"strides", std::vector<int64_t>{1}}, {"pads", std::vector<int64_t>{p, p}},
                      {"dilations", std::vector<int64_t>{1}}, {"group", int64_t(1)}});
}

std::string NetBuilder::bn(const std::string& m, const std::string& x, int64_t c, float eps) {
  std::vector<std::string> ins{x};
  ins.push_back(g_.add_weight(m + ".weight", init_uniform(m + ".weight", {c}, 0.5f, 1.5f)));
  ins.push_back(g_.add_weight(m + ".bias", init_uniform(m + ".bias", {c}, -0.2f, 0.2f)));
  ins.push_back(g_.add_weight(m + ".running_mean", init_uniform(m + ".running_mean", {c}, -0.2f, 0.2f)));
  ins.push_back(g_.add_weight(m + ".running_var", init_uniform(m + ".running_var", {c}, 0.5f, 2.0f)));
  return g_.add_node(OpType::BatchNorm, m, std::move(ins), {{"epsilon", eps}});
}

std::string NetBuilder::linear(const std::string& m, const std::string& x, int64_t in, int64_t out) {
  const float a = float(std::sqrt(3.0 / double(in))), b = float(1.0 / std::sqrt(double(in)));
  const auto& w = g_.add_weight(m + ".weight", init_uniform(m + ".weight", {out, in}, -a, a));
  const auto& bi = g_.add_weight(m + ".bias", init_uniform(m + ".bias", {out}, -b, b));
  return g_.add_node(OpType::Gemm, m, {x, w, bi}, {{"transB", int64_t(1)}});
}

std::string NetBuilder::layer_norm(const std::string& m, const std::string& x, int64_t d, float eps) {
  const auto& w = g_.add_weight(m + ".weight", init_uniform(m + ".weight", {d}, 0.5f, 1.5f));
  const auto& b = g_.add_weight(m + ".bias", init_uniform(m + ".bias", {d}, -0.2f, 0.2f));
  return g_.add_node(OpType::LayerNorm, m, {x, w, b}, {{"axis", int64_t(-1)}, {"epsilon", eps}});
}

std::string NetBuilder::op(OpType t, const std::string& name, std::vector<std::string> ins, ir::Attrs a) {
  return g_.add_node(t, name, std::move(ins), std::move(a));
}

std::string NetBuilder::reshape(const std::string& name, const std::string& x, std::vector<int64_t> shape) {
  return g_.add_node(OpType::Reshape, name, {x}, {{"shape", std::move(shape)}});
}

std::string NetBuilder::resize2x(const std::string& name, const std::string& x) {
  // F.interpolate(scale_factor=2, mode="bilinear", align_corners=False)
  return g_.add_node(OpType::Resize, name, {x},
                     {{"mode", std::string("linear")},
                      {"coordinate_transformation_mode", std::string("pytorch_half_pixel")},
                      {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
}

std::string NetBuilder::constant(const std::string& name, float v) {
  if (!g_.is_weight(name)) g_.add_weight(name, Tensor({1}, std::vector<float>{v}));
  return name;
}

}  // namespace vilrt::models
