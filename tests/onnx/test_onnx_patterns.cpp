// The ONNX import and the native compile path recognise decomposed HardSwish / GELU / LayerNorm
// through the same pass (compiler::canonicalize_ops): one graph, written once as a table of steps,
// is built both as an ONNX model (protobuf) and as an ir::Graph; the graph the importer returns and
// the native graph after the pass have the same nodes (op, inputs, outputs, attributes), the same
// per-pattern counts, and compute what the decomposed graph computes (reference executor, FP32,
// 1e-5 relative). Only node names differ: the importer names fused nodes after their module scope.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <variant>

#include <onnx/onnx_pb.h>

#include "vilrt/compiler/passes.h"
#include "vilrt/ir/graph.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"

using namespace vilrt;
using ir::OpType;

namespace {

struct Step {
  const char* onnx_op;
  OpType op;
  std::string name;  // PyTorch-style scope path
  std::vector<std::string> ins;
  std::string out;
  ir::Attrs attrs;
};

struct Model {
  std::vector<std::pair<std::string, Shape>> inputs;
  std::vector<std::pair<std::string, Tensor>> weights;
  std::vector<Step> steps;
  std::vector<std::string> outputs;
};

const float kSixth = 1.f / 6.f;

// Every pattern form the pass knows, plus a HardSigmoid whose alpha is 1e-5 (relative) off 1/6:
// outside kPatternTolerance, so neither path may fuse it.
Model decomposed_model() {
  Model m;
  m.inputs = {{"x", {1, 8, 3, 3}}, {"v", {2, 4, 16}}, {"u", {2, 4, 16}}};
  auto scalar = [&](const std::string& n, float v) { m.weights.emplace_back(n, Tensor({}, std::vector<float>{v})); };
  scalar("sqrt2", float(M_SQRT2));
  scalar("rsqrt2", float(M_SQRT1_2));
  scalar("one", 1.f);
  scalar("half", 0.5f);
  scalar("two", 2.f);
  scalar("eps", 1e-5f);
  Tensor gamma({16}), beta({16});
  for (int i = 0; i < 16; ++i) gamma.data[size_t(i)] = 0.5f + 0.0625f * float(i), beta.data[size_t(i)] = 0.1f * float(i % 5) - 0.2f;
  m.weights.emplace_back("ln.weight", gamma);
  m.weights.emplace_back("ln.bias", beta);
  const ir::Attrs last{{"axes", std::vector<int64_t>{-1}}, {"keepdims", int64_t(1)}};
  const ir::Attrs last2{{"axes", std::vector<int64_t>{-2, -1}}, {"keepdims", int64_t(1)}};
  m.steps = {
      // x * HardSigmoid(x; 1/6, 1/2)
      {"HardSigmoid", OpType::HardSigmoid, "/blk/act/HardSigmoid", {"x"}, "hsig", {{"alpha", kSixth}, {"beta", 0.5f}}},
      {"Mul", OpType::Mul, "/blk/act/Mul", {"x", "hsig"}, "hs", {}},
      // ((1 + erf(v / sqrt 2)) * v) * 0.5
      {"Div", OpType::Div, "/mlp/act/Div", {"v", "sqrt2"}, "g.d", {}},
      {"Erf", OpType::Erf, "/mlp/act/Erf", {"g.d"}, "g.e", {}},
      {"Add", OpType::Add, "/mlp/act/Add", {"g.e", "one"}, "g.a", {}},
      {"Mul", OpType::Mul, "/mlp/act/Mul", {"g.a", "v"}, "g.m", {}},
      {"Mul", OpType::Mul, "/mlp/act/Mul_1", {"g.m", "half"}, "ge", {}},
      // LayerNorm over the last axis with gamma and beta
      {"ReduceMean", OpType::ReduceMean, "/ln/ReduceMean", {"ge"}, "ln.mean", last},
      {"Sub", OpType::Sub, "/ln/Sub", {"ge", "ln.mean"}, "ln.d", {}},
      {"Pow", OpType::Pow, "/ln/Pow", {"ln.d", "two"}, "ln.sq", {}},
      {"ReduceMean", OpType::ReduceMean, "/ln/ReduceMean_1", {"ln.sq"}, "ln.var", last},
      {"Add", OpType::Add, "/ln/Add", {"ln.var", "eps"}, "ln.ve", {}},
      {"Sqrt", OpType::Sqrt, "/ln/Sqrt", {"ln.ve"}, "ln.sd", {}},
      {"Div", OpType::Div, "/ln/Div", {"ln.d", "ln.sd"}, "ln.n", {}},
      {"Mul", OpType::Mul, "/ln/Mul", {"ln.n", "ln.weight"}, "ln.s", {}},
      {"Add", OpType::Add, "/ln/Add_1", {"ln.s", "ln.bias"}, "ln", {}},
      // (u * 0.5) * (1 + erf((1/sqrt 2) * u))
      {"Mul", OpType::Mul, "/mlp2/act/Mul", {"rsqrt2", "u"}, "g2.d", {}},
      {"Erf", OpType::Erf, "/mlp2/act/Erf", {"g2.d"}, "g2.e", {}},
      {"Add", OpType::Add, "/mlp2/act/Add", {"one", "g2.e"}, "g2.a", {}},
      {"Mul", OpType::Mul, "/mlp2/act/Mul_1", {"u", "half"}, "g2.h", {}},
      {"Mul", OpType::Mul, "/mlp2/act/Mul_2", {"g2.h", "g2.a"}, "ge2", {}},
      // LayerNorm over the two trailing axes, no affine, (d * d) for the square
      {"ReduceMean", OpType::ReduceMean, "/ln2/ReduceMean", {"ge2"}, "ln2.mean", last2},
      {"Sub", OpType::Sub, "/ln2/Sub", {"ge2", "ln2.mean"}, "ln2.d", {}},
      {"Mul", OpType::Mul, "/ln2/Mul", {"ln2.d", "ln2.d"}, "ln2.sq", {}},
      {"ReduceMean", OpType::ReduceMean, "/ln2/ReduceMean_1", {"ln2.sq"}, "ln2.var", last2},
      {"Add", OpType::Add, "/ln2/Add", {"eps", "ln2.var"}, "ln2.ve", {}},
      {"Sqrt", OpType::Sqrt, "/ln2/Sqrt", {"ln2.ve"}, "ln2.sd", {}},
      {"Div", OpType::Div, "/ln2/Div", {"ln2.d", "ln2.sd"}, "ln2", {}},
      // near miss: alpha 1e-5 (relative) away from 1/6
      {"HardSigmoid", OpType::HardSigmoid, "/miss/act/HardSigmoid", {"x"}, "miss.h", {{"alpha", kSixth * (1.f + 1e-5f)}, {"beta", 0.5f}}},
      {"Mul", OpType::Mul, "/miss/act/Mul", {"x", "miss.h"}, "miss", {}},
  };
  m.outputs = {"hs", "ln", "ln2", "miss"};
  return m;
}

ir::Graph native_graph(const Model& m) {
  ir::Graph g;
  g.name = "patterns";
  for (const auto& [n, s] : m.inputs) g.add_input(n, s);
  for (const auto& [n, t] : m.weights) g.add_weight(n, t);
  for (const auto& s : m.steps) g.add_node(s.op, s.name, s.ins, s.attrs, {s.out});
  for (const auto& o : m.outputs) g.add_output(o);
  ir::verify(g);
  return g;
}

std::string onnx_bytes(const Model& m) {
  ::onnx::ModelProto p;
  p.set_ir_version(7);
  p.set_producer_name("test");
  auto* op = p.add_opset_import();
  op->set_domain("");
  op->set_version(13);
  auto& g = *p.mutable_graph();
  g.set_name("patterns");
  for (const auto& [n, s] : m.inputs) {
    auto* vi = g.add_input();
    vi->set_name(n);
    auto* tt = vi->mutable_type()->mutable_tensor_type();
    tt->set_elem_type(1);
    for (int64_t d : s) tt->mutable_shape()->add_dim()->set_dim_value(d);
  }
  for (const auto& [n, t] : m.weights) {
    auto* w = g.add_initializer();
    w->set_name(n);
    w->set_data_type(1);
    for (int64_t d : t.shape) w->add_dims(d);
    for (float x : t.data) w->add_float_data(x);
  }
  for (const auto& s : m.steps) {
    auto* n = g.add_node();
    n->set_op_type(s.onnx_op);
    n->set_name(s.name);
    for (const auto& i : s.ins) n->add_input(i);
    n->add_output(s.out);
    for (const auto& [k, v] : s.attrs) {
      auto* a = n->add_attribute();
      a->set_name(k);
      if (auto* i = std::get_if<int64_t>(&v)) a->set_type(::onnx::AttributeProto::INT), a->set_i(*i);
      else if (auto* f = std::get_if<float>(&v)) a->set_type(::onnx::AttributeProto::FLOAT), a->set_f(*f);
      else if (auto* is = std::get_if<std::vector<int64_t>>(&v)) {
        a->set_type(::onnx::AttributeProto::INTS);
        for (int64_t x : *is) a->add_ints(x);
      } else {
        ADD_FAILURE() << "attribute kind not written by this test: " << k;
      }
    }
  }
  for (const auto& o : m.outputs) {
    auto* vi = g.add_output();
    vi->set_name(o);
    vi->mutable_type()->mutable_tensor_type()->set_elem_type(1);
  }
  return p.SerializeAsString();
}

ir::Graph import(const std::string& bytes, bool fuse) {
  vilrt::onnx::ImportOptions o;
  o.fuse_patterns = fuse;
  return vilrt::onnx::import_onnx_bytes({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}, "patterns.onnx", o);
}

// Nodes equal but for their names: op, inputs, outputs and attributes, in order.
void expect_same_nodes(const ir::Graph& a, const ir::Graph& b) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (size_t i = 0; i < a.nodes.size(); ++i) {
    SCOPED_TRACE("node " + std::to_string(i) + " '" + a.nodes[i].name + "' / '" + b.nodes[i].name + "'");
    EXPECT_EQ(ir::op_name(a.nodes[i].op), ir::op_name(b.nodes[i].op));
    EXPECT_EQ(a.nodes[i].inputs, b.nodes[i].inputs);
    EXPECT_EQ(a.nodes[i].outputs, b.nodes[i].outputs);
    EXPECT_TRUE(a.nodes[i].attrs == b.nodes[i].attrs);
  }
  for (const auto& [n, t] : a.weights) {
    ASSERT_TRUE(b.weights.count(n)) << n;
    EXPECT_EQ(t.shape, b.weights.at(n).shape) << n;
    EXPECT_EQ(t.data, b.weights.at(n).data) << n;
  }
  EXPECT_EQ(a.weights.size(), b.weights.size());
}

std::map<std::string, Tensor> seeded_inputs(const ir::Graph& g) {
  std::map<std::string, Tensor> in;
  uint64_t seed = 3;
  for (const auto& i : g.inputs) {
    Tensor t(i.shape);
    fill_uniform(t, seed++, -2.f, 2.f);
    in[i.name] = std::move(t);
  }
  return in;
}

double rel_diff(const Tensor& a, const Tensor& ref) {
  if (a.shape != ref.shape) return INFINITY;
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < a.data.size(); ++i) {
    d = std::max(d, double(std::fabs(a.data[i] - ref.data[i])));
    m = std::max(m, double(std::fabs(ref.data[i])));
  }
  return d / m;
}

TEST(OnnxPatterns, ImportAndNativePassFuseTheSame) {
  const Model m = decomposed_model();
  const ir::Graph decomposed = native_graph(m);

  ir::Graph native = decomposed;
  compiler::PassContext ctx;
  std::map<std::string, int> counts;
  compiler::canonicalize_ops(native, ctx, compiler::CanonicalizeOptions{}, &counts);
  compiler::remove_unreachable(native, ctx);  // the unread scalar constants, as the importer drops them
  ir::verify(native);

  const std::string bytes = onnx_bytes(m);
  const ir::Graph imported = import(bytes, true);

  // What was fused: 1 HardSwish, 2 Gelu, 2 LayerNorm; the near miss stays HardSigmoid * x.
  std::map<std::string, int> hist;
  for (const auto& n : native.nodes) ++hist[ir::op_name(n.op)];
  EXPECT_EQ(hist, (std::map<std::string, int>{{"HardSwish", 1}, {"Gelu", 2}, {"LayerNorm", 2}, {"HardSigmoid", 1}, {"Mul", 1}}));
  EXPECT_EQ(counts, (std::map<std::string, int>{{"layernorm", 2}, {"gelu", 2}, {"hardswish", 1}}));
  for (const auto& n : native.nodes) {
    if (n.op != OpType::LayerNorm) continue;
    const bool affine = n.outputs[0] == "ln";
    const std::vector<std::string> want = affine ? std::vector<std::string>{"ge", "ln.weight", "ln.bias"} : std::vector<std::string>{"ge2"};
    EXPECT_EQ(n.inputs, want);
    EXPECT_EQ(n.attr_int("axis", -99), affine ? 2 : 1);
    EXPECT_FLOAT_EQ(n.attr_float("epsilon", 0.f), 1e-5f);
  }

  // The importer's graph is the native pass's result, node for node.
  expect_same_nodes(imported, native);
  EXPECT_EQ(imported.metadata.at("onnx.fused.layernorm"), "2");
  EXPECT_EQ(imported.metadata.at("onnx.fused.gelu"), "2");
  EXPECT_EQ(imported.metadata.at("onnx.fused.hardswish"), "1");
  // ... and the importer has no matcher of its own: unfused import + the same pass = the same graph.
  ir::Graph unfused = import(bytes, false);
  EXPECT_EQ(unfused.nodes.size(), m.steps.size());
  compiler::PassContext ctx2;
  compiler::canonicalize_ops(unfused, ctx2);
  compiler::remove_unreachable(unfused, ctx2);
  expect_same_nodes(unfused, native);

  // Names: the pass keeps the last node's name; the importer names fused nodes after the scope.
  std::vector<std::string> native_names, imported_names;
  for (size_t i = 0; i < native.nodes.size(); ++i) {
    native_names.push_back(native.nodes[i].name);
    imported_names.push_back(imported.nodes[i].name);
  }
  EXPECT_EQ(native_names, (std::vector<std::string>{"/blk/act/Mul", "/mlp/act/Mul_1", "/ln/Add_1", "/mlp2/act/Mul_2", "/ln2/Div",
                                                    "/miss/act/HardSigmoid", "/miss/act/Mul"}));
  EXPECT_EQ(imported_names, (std::vector<std::string>{"/blk/act/HardSwish", "/mlp/act/Gelu", "/ln/LayerNorm", "/mlp2/act/Gelu",
                                                      "/ln2/LayerNorm", "/miss/act/HardSigmoid", "/miss/act/Mul"}));

  // Same outputs as the decomposed graph (reference executor, FP32).
  const auto in = seeded_inputs(decomposed);
  const auto want = ref::Executor(decomposed).run(in);
  const auto got = ref::Executor(imported).run(in);
  for (const auto& o : m.outputs) EXPECT_LE(rel_diff(got.at(o), want.at(o)), 1e-5) << o;
}

}  // namespace
