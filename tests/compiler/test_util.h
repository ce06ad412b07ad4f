// Helpers for the compiler tests: seeded tensors, small-graph builders, reference comparisons.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/compiler/passes.h"
#include "vilrt/ir/graph.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/executor.h"

namespace vilrt::testing {

using ir::OpType;

inline Tensor rnd(Shape s, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, lo, hi);
  return t;
}

inline std::map<std::string, Tensor> random_inputs(const ir::Graph& g, uint64_t seed = 7) {
  std::map<std::string, Tensor> m;
  for (const auto& in : g.inputs) m[in.name] = rnd(in.shape, seed++);
  return m;
}

// max |a - ref| / max |ref|
inline double rel_diff(const Tensor& a, const Tensor& ref) {
  EXPECT_EQ(a.shape, ref.shape);
  if (a.shape != ref.shape) return INFINITY;
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < a.data.size(); ++i) {
    d = std::max(d, double(std::fabs(a.data[i] - ref.data[i])));
    m = std::max(m, double(std::fabs(ref.data[i])));
    if (!std::isfinite(a.data[i])) return INFINITY;
  }
  return d / m;
}

inline std::map<std::string, Tensor> run_ref(const ir::Graph& g, const std::map<std::string, Tensor>& in) {
  return ref::Executor(g).run(in);
}

// Runs `pass` on a copy of g and checks the reference executor gives the same outputs (rel 1e-5).
// Returns the rewritten graph.
inline ir::Graph check_pass(const ir::Graph& g0, compiler::PassFn pass, int* rewrites = nullptr, double tol = 1e-5) {
  ir::Graph before = g0;
  ir::verify(before);
  ir::Graph after = before;
  compiler::PassContext ctx;
  const int n = pass(after, ctx);
  if (rewrites) *rewrites = n;
  ir::verify(after);
  const auto in = random_inputs(before);
  const auto a = run_ref(before, in), b = run_ref(after, in);
  for (const auto& [name, t] : a) {
    EXPECT_TRUE(b.count(name)) << name;
    if (b.count(name)) EXPECT_LE(rel_diff(b.at(name), t), tol) << "output " << name;
  }
  return after;
}

inline int count_op(const ir::Graph& g, OpType op) {
  int n = 0;
  for (const auto& x : g.nodes) n += x.op == op;
  return n;
}

// Plan (plain executor) vs reference executor on the source graph.
inline double plan_vs_reference(const ir::Graph& src, const plan::Plan& p, uint64_t seed = 11) {
  const auto in = random_inputs(src, seed);
  const auto want = run_ref(src, in);
  const auto got = plan_exec::run_plan(p, in);
  double worst = 0;
  for (const auto& [name, t] : want) {
    EXPECT_TRUE(got.count(name)) << name;
    if (got.count(name)) worst = std::max(worst, rel_diff(got.at(name), t));
  }
  return worst;
}

// ---- small-graph building ----
struct G {
  ir::Graph g;
  uint64_t seed = 100;
  std::string w(const std::string& name, Shape s, float lo = -0.5f, float hi = 0.5f) {
    return g.add_weight(name, rnd(std::move(s), seed++, lo, hi));
  }
  std::string scalar(const std::string& name, float v) { return g.add_weight(name, Tensor({1}, std::vector<float>{v})); }
  std::string conv(const std::string& name, const std::string& x, int64_t cin, int64_t cout, int64_t k, int64_t stride = 1,
                   int64_t group = 1, bool bias = true) {
    std::vector<std::string> ins{x, w(name + ".weight", {cout, cin / group, k, k})};
    if (bias) ins.push_back(w(name + ".bias", {cout}));
    const int64_t p = k / 2;
    return g.add_node(OpType::Conv, name, ins,
                      {{"strides", std::vector<int64_t>{stride, stride}}, {"pads", std::vector<int64_t>{p, p, p, p}}, {"group", group}});
  }
  std::string bn(const std::string& name, const std::string& x, int64_t c) {
    return g.add_node(OpType::BatchNorm, name,
                      {x, w(name + ".weight", {c}, 0.5f, 1.5f), w(name + ".bias", {c}, -0.2f, 0.2f),
                       w(name + ".running_mean", {c}, -0.2f, 0.2f), w(name + ".running_var", {c}, 0.5f, 2.f)},
                      {{"epsilon", 1e-5f}});
  }
  std::string op(OpType t, const std::string& name, std::vector<std::string> ins, ir::Attrs a = {}) {
    return g.add_node(t, name, std::move(ins), std::move(a));
  }
  std::string reshape(const std::string& name, const std::string& x, std::vector<int64_t> s) {
    return g.add_node(OpType::Reshape, name, {x}, {{"shape", std::move(s)}});
  }
};

}  // namespace vilrt::testing
