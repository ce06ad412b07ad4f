// The reference executor: input checks, training-only nodes, intermediates.
#include <gtest/gtest.h>

#include "vilrt/error.h"
#include "vilrt/reference/executor.h"

using namespace vilrt;
using namespace vilrt::ir;

namespace {
Graph graph() {
  Graph g;
  g.add_input("x", {1, 2});
  g.add_weight("w", Tensor({1}, std::vector<float>{3.f}));
  std::string y = g.add_node(OpType::Mul, "m", {"x", "w"});
  g.add_output(g.add_node(OpType::Relu, "r", {y}));
  const std::string a = g.add_node(OpType::Sigmoid, "aux", {y});
  g.nodes.back().training_only = true;
  g.training_outputs.push_back(a);
  verify(g);
  return g;
}

std::string error_of(const std::function<void()>& f) {
  try { f(); } catch (const Error& e) { return e.what(); }
  return "(no error)";
}
}  // namespace

TEST(Executor, RunsAndSkipsTrainingOnly) {
  Graph g = graph();
  ref::Executor ex(g);
  auto out = ex.run({{"x", Tensor({1, 2}, std::vector<float>{-1.f, 2.f})}});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out.at("r").data, (std::vector<float>{0.f, 6.f}));
  ref::Executor ex2(g, {.run_training_only = true});
  out = ex2.run({{"x", Tensor({1, 2}, std::vector<float>{0.f, 0.f})}});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out.at("aux").data, (std::vector<float>{0.5f, 0.5f}));
}

TEST(Executor, KeepsIntermediatesOnRequest) {
  Graph g = graph();
  ref::Executor ex(g, {.keep_intermediates = true});
  auto out = ex.run({{"x", Tensor({1, 2}, std::vector<float>{1.f, 2.f})}});
  EXPECT_EQ(out.at("m").data, (std::vector<float>{3.f, 6.f}));
}

TEST(Executor, InputErrorsNameTheInput) {
  Graph g = graph();
  ref::Executor ex(g);
  EXPECT_NE(error_of([&] { ex.run({}); }).find("input 'x' (1x2) was not given"), std::string::npos);
  EXPECT_NE(error_of([&] { ex.run({{"x", Tensor({2, 2})}}); }).find("input 'x' has shape 2x2, the model expects 1x2"),
            std::string::npos);
  EXPECT_NE(error_of([&] { ex.run({{"x", Tensor({1, 2})}, {"y", Tensor({1})}}); }).find("'y' is not an input of the model (inputs: x)"),
            std::string::npos);
}
