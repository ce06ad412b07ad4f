// IR: building, topological order, shape inference, save/load round trip.
#include <gtest/gtest.h>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/ir/stats.h"

using namespace vilrt;
using namespace vilrt::ir;

namespace {
Graph small_graph() {
  Graph g;
  g.name = "small";
  g.producer = "test";
  g.metadata["k"] = "v";
  g.add_input("x", {1, 3, 7, 9});
  Tensor w({5, 3, 3, 3});
  fill_uniform(w, 7, -1, 1);
  Tensor b({5});
  fill_uniform(b, 8, -1, 1);
  g.add_weight("conv.weight", w);
  g.add_weight("conv.bias", b);
  std::string y = g.add_node(OpType::Conv, "conv", {"x", "conv.weight", "conv.bias"},
                             {{"strides", std::vector<int64_t>{2, 2}}, {"pads", std::vector<int64_t>{1, 1, 1, 1}}});
  y = g.add_node(OpType::HardSigmoid, "act", {y}, {{"alpha", 0.25f}, {"beta", 0.5f}});
  y = g.add_node(OpType::Resize, "up", {y}, {{"mode", std::string("linear")}, {"scales", std::vector<float>{1, 1, 2, 2}}});
  g.add_output(y);
  return g;
}
}  // namespace

TEST(Graph, InfersShapes) {
  Graph g = small_graph();
  verify(g);
  EXPECT_EQ(g.shape_of("conv"), (Shape{1, 5, 4, 5}));
  EXPECT_EQ(g.shape_of("up"), (Shape{1, 5, 8, 10}));
}

TEST(Graph, TopoSortRestoresOrderStably) {
  Graph g = small_graph();
  std::swap(g.nodes[0], g.nodes[2]);
  topo_sort(g);
  EXPECT_EQ(g.nodes[0].name, "conv");
  EXPECT_EQ(g.nodes[1].name, "act");
  EXPECT_EQ(g.nodes[2].name, "up");
}

TEST(Graph, SaveLoadRoundTripIsBitExact) {
  Graph g = small_graph();
  verify(g);
  const auto bytes = serialize(g);
  Graph h = deserialize(bytes);
  EXPECT_EQ(serialize(h), bytes);
  EXPECT_EQ(h.name, "small");
  EXPECT_EQ(h.metadata.at("k"), "v");
  ASSERT_EQ(h.nodes.size(), 3u);
  EXPECT_EQ(h.nodes[1].attr_float("alpha", 0), 0.25f);
  EXPECT_EQ(h.nodes[2].attr_floats("scales"), (std::vector<float>{1, 1, 2, 2}));
  for (const auto& [name, w] : g.weights) {
    ASSERT_TRUE(h.weights.count(name));
    EXPECT_EQ(h.weights.at(name).shape, w.shape);
    EXPECT_EQ(0, std::memcmp(h.weights.at(name).ptr(), w.ptr(), w.data.size() * 4)) << name;
  }
}

TEST(Graph, FileRoundTrip) {
  Graph g = small_graph();
  verify(g);
  const auto path = std::filesystem::path(testing::TempDir()) / "small.vgraph";
  save(g, path);
  Graph h = load(path);
  EXPECT_EQ(serialize(h), serialize(g));
}

TEST(Graph, SerializationIsDeterministic) {
  Graph a = small_graph(), b = small_graph();
  EXPECT_EQ(serialize(a), serialize(b));
}

TEST(Graph, EveryOpHasATableRow) {
  ASSERT_EQ(all_ops().size(), size_t(OpType::kCount));
  for (size_t i = 0; i < all_ops().size(); ++i) {
    EXPECT_EQ(size_t(all_ops()[i].type), i);
    ASSERT_TRUE(op_from_name(all_ops()[i].name).has_value());
    EXPECT_EQ(size_t(*op_from_name(all_ops()[i].name)), i);
  }
}

TEST(Graph, BroadcastShapes) {
  EXPECT_EQ(broadcast_shapes({2, 1, 3}, {4, 1}), (Shape{2, 4, 3}));
  EXPECT_EQ(broadcast_shapes({1}, {1, 5, 2, 2}), (Shape{1, 5, 2, 2}));
  EXPECT_THROW(broadcast_shapes({2, 3}, {4, 3}), Error);
}

TEST(Graph, ParamsExcludeBatchNormStatsAndConstants) {
  Graph g;
  g.add_input("x", {1, 2, 3, 3});
  g.add_weight("a.weight", Tensor({4, 2, 1, 1}, 1.f));
  for (const char* s : {"b.weight", "b.bias", "b.running_mean", "b.running_var"}) g.add_weight(s, Tensor({4}, 1.f));
  g.add_weight("const.two", Tensor({1}, 2.f));
  std::string y = g.add_node(OpType::Conv, "a", {"x", "a.weight"});
  y = g.add_node(OpType::BatchNorm, "b", {y, "b.weight", "b.bias", "b.running_mean", "b.running_var"});
  y = g.add_node(OpType::Mul, "m", {y, "const.two"});
  g.add_output(y);
  verify(g);
  const auto p = count_params(g);
  EXPECT_EQ(p.total, 8 + 4 + 4);
  EXPECT_EQ(p.by_part.at("a"), 8);
  EXPECT_EQ(p.by_part.at("b"), 8);
  const auto m = count_macs(g);
  EXPECT_EQ(m.by_op.at("Conv"), 4.0 * 9 * 2);       // out numel x Cin x k x k
  EXPECT_EQ(m.by_op.at("BatchNorm"), 2.0 * 4 * 9);  // fvcore: 2 x numel (affine)
}
