// Small graph-building helpers for the LiteViLNet builder: module-shaped calls that add IR nodes
// and seeded weights with PyTorch's parameter names. Internal to models/.
#pragma once

#include <string>

#include "vilrt/ir/graph.h"

namespace vilrt::models {

class NetBuilder {
 public:
  NetBuilder(ir::Graph& g, uint64_t seed) : g_(g), seed_(seed) {}

  // nn.Conv2d / nn.Conv1d named `m` (weights m.weight, m.bias).
  std::string conv(const std::string& m, const std::string& x, int64_t cin, int64_t cout, int64_t k,
                   int64_t stride = 1, int64_t groups = 1, bool bias = false, int64_t dilation = 1);
  // Just the weights of a conv (names m.weight, m.bias; bias "" when absent), and applying them.
  std::pair<std::string, std::string> conv_weights(const std::string& m, int64_t cin, int64_t cout, int64_t k,
                                                   int64_t groups, bool bias);
  std::string conv_apply(const std::string& node, const std::string& x, const std::string& w, const std::string& b,
                         int64_t k, int64_t stride, int64_t groups, int64_t dilation);
  std::string conv1d(const std::string& m, const std::string& x, int64_t k);
  std::string bn(const std::string& m, const std::string& x, int64_t c, float eps = 1e-5f);
  std::string linear(const std::string& m, const std::string& x, int64_t in, int64_t out);
  std::string layer_norm(const std::string& m, const std::string& x, int64_t d, float eps = 1e-5f);
  std::string op(ir::OpType t, const std::string& name, std::vector<std::string> ins, ir::Attrs a = {});
  std::string reshape(const std::string& name, const std::string& x, std::vector<int64_t> shape);
  std::string resize2x(const std::string& name, const std::string& x);
  std::string constant(const std::string& name, float v);

  ir::Graph& graph() { return g_; }

 private:
  Tensor init_uniform(const std::string& name, Shape s, float lo, float hi);
  ir::Graph& g_;
  uint64_t seed_;
};

}  // namespace vilrt::models
