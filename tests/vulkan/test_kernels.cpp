// Every shader family against ref::run_node on odd shapes (channels 3, 13, 24, 960; odd spatial
// sizes), in FP32 (<= 1e-4 normwise relative), FP16 storage and FP16 arithmetic where the device
// has them (bounds in harness.h).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "harness.h"

namespace vilrt::vktest {
namespace {

using ir::Node;
using ir::OpType;

Node conv_node(int64_t group, std::vector<int64_t> k, std::vector<int64_t> s, std::vector<int64_t> p,
               std::vector<int64_t> d, const std::string& act = "none") {
  Node n;
  n.name = "conv";
  n.op = OpType::FusedConv;
  n.attrs["group"] = group;
  n.attrs["kernel_shape"] = k;
  n.attrs["strides"] = s;
  n.attrs["pads"] = p;
  n.attrs["dilations"] = d;
  n.attrs["activation"] = act;
  return n;
}

struct ConvSpec {
  int64_t C, OC, H, W, K, S, P, D, G;
  std::string act;
  bool bias, residual, blend;
};

void run_conv(const ConvSpec& s, uint64_t seed) {
  Case c;
  c.node = conv_node(s.G, {s.K, s.K}, {s.S, s.S}, {s.P, s.P, s.P, s.P}, {s.D, s.D}, s.act);
  c.inputs.push_back(rnd({1, s.C, s.H, s.W}, seed));
  c.inputs.push_back(rnd({s.OC, s.C / s.G, s.K, s.K}, seed + 1, -0.5f, 0.5f));
  c.inputs.push_back(s.bias ? rnd({s.OC}, seed + 2) : Tensor());
  const int64_t OH = (s.H + 2 * s.P - s.D * (s.K - 1) - 1) / s.S + 1, OW = (s.W + 2 * s.P - s.D * (s.K - 1) - 1) / s.S + 1;
  if (s.residual || s.blend) c.inputs.push_back(s.residual ? rnd({1, s.OC, OH, OW}, seed + 3) : Tensor());
  if (s.blend) {
    c.inputs.push_back(rnd({1, s.OC, OH, OW}, seed + 4));
    c.inputs.push_back(rnd({1, s.OC, OH, OW}, seed + 5));
  }
  check_node(c, fmt::format("conv C{} OC{} {}x{} k{} s{} p{} d{} g{} {}", s.C, s.OC, s.H, s.W, s.K, s.S, s.P, s.D, s.G, s.act));
}

TEST(VulkanConv, Pointwise) {
  run_conv({13, 24, 7, 9, 1, 1, 0, 1, 1, "none", true, false, false}, 1);
  run_conv({3, 13, 5, 11, 1, 1, 0, 1, 1, "relu", true, true, false}, 2);
  run_conv({960, 24, 3, 5, 1, 1, 0, 1, 1, "hardswish", true, false, false}, 3);
  run_conv({24, 960, 3, 5, 1, 1, 0, 1, 1, "gelu", false, false, false}, 4);
  run_conv({40, 33, 9, 13, 1, 1, 0, 1, 1, "sigmoid", false, false, true}, 5);
}

}  // namespace
}  // namespace vilrt::vktest
