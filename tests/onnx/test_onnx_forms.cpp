// Other exporters' forms through the ONNX frontend: Clip (bounds as inputs and as attributes),
// Einsum, Gemm transA, and the ONNX-level rewrites (torch.lerp's Where, a written-out softmax and
// sigmoid, ReLU6 HardSwish). Each imported graph runs on the reference executor against values
// computed here from the definition; forms vilrt cannot import fail naming node, op and what.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include <onnx/onnx_pb.h>

#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

using namespace vilrt;
namespace vo = vilrt::onnx;

namespace {

struct Model {
  ::onnx::ModelProto m;
  explicit Model(int opset) {
    m.set_ir_version(7);
    m.add_opset_import()->set_version(opset);
    m.mutable_graph()->set_name("g");
  }
  ::onnx::GraphProto& g() { return *m.mutable_graph(); }
  void input(const std::string& name, const Shape& dims) {
    auto* tt = g().add_input();
    tt->set_name(name);
    auto* t = tt->mutable_type()->mutable_tensor_type();
    t->set_elem_type(1);
    for (int64_t d : dims) t->mutable_shape()->add_dim()->set_dim_value(d);
  }
  void output(const std::string& name) {
    auto* vi = g().add_output();
    vi->set_name(name);
    vi->mutable_type()->mutable_tensor_type()->set_elem_type(1);
  }
  // A constant: rank 0 when dims is empty; int64 when ints.
  void init(const std::string& name, const Shape& dims, const std::vector<float>& v, bool ints = false) {
    auto* t = g().add_initializer();
    t->set_name(name);
    t->set_data_type(ints ? 7 : 1);
    for (int64_t d : dims) t->add_dims(d);
    for (float x : v) ints ? t->add_int64_data(int64_t(x)) : t->add_float_data(x);
  }
  ::onnx::NodeProto* node(const std::string& op, std::vector<std::string> ins, std::string out, const std::string& name = "") {
    auto* n = g().add_node();
    n->set_op_type(op);
    n->set_name(name.empty() ? out : name);
    for (auto& i : ins) n->add_input(i);
    n->add_output(out);
    return n;
  }
  static void attr(::onnx::NodeProto* n, const std::string& k, float v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::FLOAT);
    a->set_f(v);
  }
  static void attr(::onnx::NodeProto* n, const std::string& k, const std::string& v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::STRING);
    a->set_s(v);
  }
  static void attr(::onnx::NodeProto* n, const std::string& k, int64_t v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::INT);
    a->set_i(v);
  }
  static void attr(::onnx::NodeProto* n, const std::string& k, const std::vector<int64_t>& v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::INTS);
    for (int64_t x : v) a->add_ints(x);
  }
  ir::Graph import() const {
    const std::string b = m.SerializeAsString();
    return vo::import_onnx_bytes({reinterpret_cast<const uint8_t*>(b.data()), b.size()}, "forms.onnx");
  }
};

Tensor random(const Shape& s, uint32_t seed, float scale = 3.f) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> d(-scale, scale);
  Tensor t(s);
  for (auto& v : t.data) v = d(g);
  return t;
}

Tensor run1(const ir::Graph& g, const std::map<std::string, Tensor>& in) {
  const auto out = ref::Executor(g).run(in);
  return out.begin()->second;
}

std::string error_of(const Model& m, ErrorCategory cat) {
  try {
    m.import();
  } catch (const Error& e) {
    EXPECT_EQ(int(e.category()), int(cat)) << e.what();
    return e.message();
  }
  ADD_FAILURE() << "no error thrown";
  return {};
}

int count_op(const ir::Graph& g, ir::OpType op) {
  int n = 0;
  for (const auto& nd : g.nodes) n += nd.op == op;
  return n;
}

}  // namespace

TEST(onnx_forms, ClipBoundsAsInputsAndAttributes) {
  struct Case { float lo, hi; bool attrs; };
  for (const Case c : {Case{0.f, 6.f, false}, Case{-1.f, 2.f, false}, Case{-1.f, 2.f, true}, Case{0.f, INFINITY, false},
                       Case{0.5f, INFINITY, true}, Case{-INFINITY, 1.5f, false}}) {
    Model m(13);
    m.input("x", {1, 3, 4, 5});
    std::vector<std::string> ins{"x"};
    if (!c.attrs) {
      if (std::isfinite(c.lo)) m.init("lo", {}, {c.lo});
      if (std::isfinite(c.hi)) m.init("hi", {}, {c.hi});
      ins.push_back(std::isfinite(c.lo) ? "lo" : "");
      if (std::isfinite(c.hi)) ins.push_back("hi");
    }
    auto* n = m.node("Clip", ins, "y");
    if (c.attrs) {  // the opset 6-10 form
      if (std::isfinite(c.lo)) Model::attr(n, "min", c.lo);
      if (std::isfinite(c.hi)) Model::attr(n, "max", c.hi);
    }
    m.output("y");
    const ir::Graph g = m.import();
    const Tensor x = random({1, 3, 4, 5}, 7);
    const Tensor y = run1(g, {{"x", x}});
    for (size_t i = 0; i < x.data.size(); ++i)
      ASSERT_NEAR(y.data[i], std::min(std::max(x.data[i], c.lo), c.hi), 1e-6f) << "clip [" << c.lo << ", " << c.hi << "] at " << i;
  }
}

TEST(onnx_forms, ClipWithDataBoundIsRefusedNamingTheNode) {
  Model m(13);
  m.input("x", {1, 4});
  m.input("b", {1});
  m.node("Clip", {"x", "b"}, "y", "my_clip");
  m.output("y");
  const std::string msg = error_of(m, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("'my_clip' (Clip)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("constant bounds"), std::string::npos) << msg;
}

// out[b,i,k] = sum_j a[b,i,j] * c[b,j,k] by loops, for the einsum cases below.
TEST(onnx_forms, EinsumContractionsMatchLoops) {
  struct Case { std::string eq; Shape a, b, out; };
  const std::vector<Case> cases = {
      {"bij,bjk->bik", {2, 3, 4}, {2, 4, 5}, {2, 3, 5}},
      {"bqd,bdn->bqn", {1, 1, 6}, {1, 6, 7}, {1, 1, 7}},
      {"bqn,bdn->bqd", {1, 1, 7}, {1, 6, 7}, {1, 1, 6}},
      {"bd,bdn->bn", {2, 6}, {2, 6, 7}, {2, 7}},
      {"bnd,bmd->bmn", {2, 3, 4}, {2, 5, 4}, {2, 5, 3}},
      {"ij,jk", {3, 4}, {4, 2}, {3, 2}},  // implicit output: ik
  };
  for (const auto& c : cases) {
    Model m(13);
    m.input("a", c.a);
    m.input("b", c.b);
    Model::attr(m.node("Einsum", {"a", "b"}, "y"), "equation", c.eq);
    m.output("y");
    const ir::Graph g = m.import();
    const Tensor a = random(c.a, 1), b = random(c.b, 2);
    const Tensor y = run1(g, {{"a", a}, {"b", b}});
    ASSERT_EQ(y.shape, c.out) << c.eq;
    // the reference: letters -> sizes, a sum over every assignment of the contracted letters
    const std::string lhs = c.eq.substr(0, c.eq.find(','));
    const std::string rhs1 = c.eq.substr(c.eq.find(',') + 1, c.eq.find("->") == std::string::npos ? std::string::npos
                                                                                                 : c.eq.find("->") - c.eq.find(',') - 1);
    std::string out = c.eq.find("->") == std::string::npos ? "ik" : c.eq.substr(c.eq.find("->") + 2);
    std::map<char, int64_t> dim;
    for (size_t k = 0; k < lhs.size(); ++k) dim[lhs[k]] = c.a[k];
    for (size_t k = 0; k < rhs1.size(); ++k) dim[rhs1[k]] = c.b[k];
    std::string all;
    for (const auto& [ch, _] : dim) all += ch;
    std::vector<double> want(y.data.size(), 0.0);
    std::map<char, int64_t> at;
    std::function<void(size_t)> rec = [&](size_t li) {
      if (li == all.size()) {
        auto off = [&](const std::string& ls, const Shape& s) {
          int64_t o = 0;
          for (size_t k = 0; k < ls.size(); ++k) o = o * s[k] + at[ls[k]];
          return o;
        };
        want[size_t(off(out, c.out))] += double(a.data[size_t(off(lhs, c.a))]) * b.data[size_t(off(rhs1, c.b))];
        return;
      }
      for (int64_t v = 0; v < dim[all[li]]; ++v) {
        at[all[li]] = v;
        rec(li + 1);
      }
    };
    rec(0);
    for (size_t i = 0; i < want.size(); ++i) ASSERT_NEAR(y.data[i], want[i], 1e-4) << c.eq << " at " << i;
  }
}

TEST(onnx_forms, EinsumPermutationAndRefusals) {
  {
    Model m(13);
    m.input("a", {2, 3, 4});
    Model::attr(m.node("Einsum", {"a"}, "y"), "equation", std::string("abc->cab"));
    m.output("y");
    const ir::Graph g = m.import();
    const Tensor a = random({2, 3, 4}, 3);
    const Tensor y = run1(g, {{"a", a}});
    ASSERT_EQ(y.shape, (Shape{4, 2, 3}));
    for (int64_t i = 0; i < 2; ++i)
      for (int64_t j = 0; j < 3; ++j)
        for (int64_t k = 0; k < 4; ++k) ASSERT_EQ(y.data[size_t((k * 2 + i) * 3 + j)], a.data[size_t((i * 3 + j) * 4 + k)]);
  }
  struct Bad { std::string eq; int inputs; std::string what; };
  for (const Bad& c : {Bad{"...ij,...jk->...ik", 2, "ellipsis"}, Bad{"ii->i", 1, "diagonal"},
                       Bad{"ij->i", 1, "sums over an index"}, Bad{"ij,jk->k", 2, "summed over input 0 alone"},
                       Bad{"ij,jk,kl->il", 3, "only one or two"}}) {
    Model m(13);
    std::vector<std::string> ins;
    for (int k = 0; k < c.inputs; ++k) {
      m.input("in" + std::to_string(k), {3, 3});
      ins.push_back("in" + std::to_string(k));
    }
    Model::attr(m.node("Einsum", ins, "y", "attn_einsum"), "equation", c.eq);
    m.output("y");
    const std::string msg = error_of(m, ErrorCategory::Unsupported);
    EXPECT_NE(msg.find("'attn_einsum' (Einsum)"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.what), std::string::npos) << c.eq << ": " << msg;
  }
}

TEST(onnx_forms, GemmTransA) {
  for (const Shape as : {Shape{3, 2}, Shape{3, 1}}) {
    Model m(13);
    m.input("a", as);
    m.init("w", {3, 4}, std::vector<float>(12, 0.f));
    std::mt19937 r(5);
    for (auto& v : *m.g().mutable_initializer(0)->mutable_float_data()) v = float(int(r() % 9) - 4) * 0.25f;
    m.init("c", {4}, {0.5f, -1.f, 0.25f, 2.f});
    auto* n = m.node("Gemm", {"a", "w", "c"}, "y");
    Model::attr(n, "transA", int64_t(1));
    Model::attr(n, "alpha", 0.5f);
    m.output("y");
    const ir::Graph g = m.import();
    const Tensor a = random(as, 9);
    const Tensor y = run1(g, {{"a", a}});
    const auto& w = m.g().initializer(0).float_data();
    const auto& c = m.g().initializer(1).float_data();
    const int64_t K = as[0], M = as[1];
    ASSERT_EQ(y.shape, (Shape{M, 4}));
    for (int64_t i = 0; i < M; ++i)
      for (int64_t j = 0; j < 4; ++j) {
        double s = 0;
        for (int64_t k = 0; k < K; ++k) s += double(a.data[size_t(k * M + i)]) * w[int(k * 4 + j)];
        ASSERT_NEAR(y.data[size_t(i * 4 + j)], 0.5 * s + c[int(j)], 1e-5);
      }
  }
}

// Exp(x - ReduceMax(x)) / ReduceSum(Exp(..)) -> one Softmax (opset 13: ReduceSum's axes as input).
TEST(onnx_forms, WrittenOutSoftmaxImportsAsSoftmax) {
  for (int opset : {11, 13, 17}) {
    Model m(opset);
    m.input("x", {1, 2, 9});
    Model::attr(m.node("ReduceMax", {"x"}, "mx"), "axes", std::vector<int64_t>{-1});
    m.node("Sub", {"x", "mx"}, "z");
    m.node("Exp", {"z"}, "e");
    if (opset >= 13) {
      m.init("ax", {1}, {-1.f}, true);
      m.node("ReduceSum", {"e", "ax"}, "s");
    } else {
      Model::attr(m.node("ReduceSum", {"e"}, "s"), "axes", std::vector<int64_t>{-1});
    }
    m.node("Div", {"e", "s"}, "y");
    m.output("y");
    const ir::Graph g = m.import();
    EXPECT_EQ(count_op(g, ir::OpType::Softmax), 1) << "opset " << opset;
    EXPECT_EQ(g.metadata.at("onnx.forms.softmax"), "1");
    const Tensor x = random({1, 2, 9}, 11, 5.f);
    const Tensor y = run1(g, {{"x", x}});
    for (int r = 0; r < 2; ++r) {
      double mx = -INFINITY, s = 0;
      for (int k = 0; k < 9; ++k) mx = std::max(mx, double(x.data[size_t(r * 9 + k)]));
      for (int k = 0; k < 9; ++k) s += std::exp(x.data[size_t(r * 9 + k)] - mx);
      for (int k = 0; k < 9; ++k) ASSERT_NEAR(y.data[size_t(r * 9 + k)], std::exp(x.data[size_t(r * 9 + k)] - mx) / s, 1e-6);
    }
  }
}

// torch.onnx's torch.lerp(s, e, w): Where(Less(w, 0.5), s + w(e - s), e - (e - s)(1 - w)).
TEST(onnx_forms, TorchLerpWhereImportsAsTheBlend) {
  for (float half : {0.5f, 0.25f}) {
    Model m(13);
    for (const char* n : {"s", "e", "w"}) m.input(n, {1, 2, 3, 3});
    m.init("half", {}, {half});
    m.init("one", {}, {1.f});
    m.node("Sub", {"e", "s"}, "d");
    m.node("Less", {"w", "half"}, "c");
    m.node("Mul", {"w", "d"}, "wd");
    m.node("Add", {"s", "wd"}, "x");
    m.node("Sub", {"one", "w"}, "omw");
    m.node("Mul", {"d", "omw"}, "dw");
    m.node("Sub", {"e", "dw"}, "yb");
    m.node("Where", {"c", "x", "yb"}, "y", "lerp_where");
    m.output("y");
    if (half != 0.5f) {  // not torch's lerp: the data Less stays refused, named
      const std::string msg = error_of(m, ErrorCategory::Unsupported);
      EXPECT_NE(msg.find("(Less)"), std::string::npos) << msg;
      continue;
    }
    const ir::Graph g = m.import();
    EXPECT_EQ(g.metadata.at("onnx.forms.lerp-where"), "1");
    const Tensor s = random({1, 2, 3, 3}, 1), e = random({1, 2, 3, 3}, 2), w = random({1, 2, 3, 3}, 3, 1.f);
    const Tensor y = run1(g, {{"s", s}, {"e", e}, {"w", w}});
    for (size_t i = 0; i < y.data.size(); ++i) ASSERT_NEAR(y.data[i], s.data[i] + w.data[i] * (e.data[i] - s.data[i]), 1e-5);
  }
}

// 1 / (1 + exp(-x)) (Reciprocal and Div forms), then * 1 -> Sigmoid; x * relu6(x + 3) / 6 -> HardSwish.
TEST(onnx_forms, WrittenOutSigmoidAndRelu6HardSwish) {
  for (bool reciprocal : {true, false}) {
    Model m(13);
    m.input("x", {1, 4, 2, 2});
    m.init("one", {}, {1.f});
    m.node("Neg", {"x"}, "n");
    m.node("Exp", {"n"}, "e");
    m.node("Add", {"e", "one"}, "d");
    if (reciprocal) {
      m.node("Reciprocal", {"d"}, "r");
      m.node("Mul", {"r", "one"}, "y");
    } else {
      m.node("Div", {"one", "d"}, "y");
    }
    m.output("y");
    const ir::Graph g = m.import();
    EXPECT_EQ(count_op(g, ir::OpType::Sigmoid), 1);
    const Tensor x = random({1, 4, 2, 2}, 4);
    const Tensor y = run1(g, {{"x", x}});
    for (size_t i = 0; i < y.data.size(); ++i) ASSERT_NEAR(y.data[i], 1.0 / (1.0 + std::exp(-x.data[i])), 1e-6);
  }
  Model m(13);
  m.input("x", {1, 4, 2, 2});
  m.init("three", {}, {3.f});
  m.init("zero", {}, {0.f});
  m.init("six", {}, {6.f});
  m.node("Add", {"x", "three"}, "a");
  m.node("Relu", {"a"}, "r");
  m.node("Clip", {"r", "zero", "six"}, "c");
  m.node("Mul", {"x", "c"}, "p");
  m.node("Div", {"p", "six"}, "y");
  m.output("y");
  const ir::Graph g = m.import();
  EXPECT_EQ(count_op(g, ir::OpType::HardSwish), 1);
  const Tensor x = random({1, 4, 2, 2}, 5, 5.f);
  const Tensor y = run1(g, {{"x", x}});
  for (size_t i = 0; i < y.data.size(); ++i)
    ASSERT_NEAR(y.data[i], x.data[i] * std::min(std::max(x.data[i] + 3.f, 0.f), 6.f) / 6.f, 1e-5);
}

// Batch dims broadcast in part ([2,1,..] against [1,3,..]) in MatMul and element-wise ops: the CPU
// engine runs them with its own kernels (none on the reference fallback) and matches the reference.
TEST(onnx_forms, PartialBatchBroadcastRunsOnCpuKernels) {
  struct Case { std::string op; Shape a, b; };
  for (const Case& c : {Case{"MatMul", {2, 1, 3, 4}, {1, 3, 4, 5}}, Case{"MatMul", {2, 3, 3, 4}, {2, 1, 4, 5}},
                        Case{"MatMul", {3, 1, 4}, {2, 1, 4, 6}}, Case{"Mul", {2, 1, 4, 5}, {1, 3, 4, 5}},
                        Case{"Sub", {2, 1, 3, 4, 5}, {2, 6, 1, 4, 5}}}) {
    Model m(13);
    m.input("a", c.a);
    m.input("b", c.b);
    m.node(c.op, {"a", "b"}, "y");
    m.output("y");
    const ir::Graph g = m.import();
    const Tensor a = random(c.a, 21), b = random(c.b, 22);
    const Tensor want = run1(g, {{"a", a}, {"b", b}});
    compiler::CompileOptions co;
    const plan::Plan plan = compiler::compile(g, co).plan;
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = 2;
    eo.log_config = false;
    auto e = rt::Engine::create(plan, eo);
    EXPECT_NE(e->describe().find("(0 on the reference fallback"), std::string::npos) << c.op << ": " << e->describe();
    auto ctx = e->create_context();
    ctx->set_input("a", rt::ConstTensorView(a));
    ctx->set_input("b", rt::ConstTensorView(b));
    ctx->run();
    const auto got = ctx->output(g.outputs[0]);
    ASSERT_EQ(got.size(), want.data.size());
    for (size_t i = 0; i < got.size(); ++i) ASSERT_NEAR(got[i], want.data[i], 1e-5) << c.op << " at " << i;
  }
}

// Sub / Div with a constant first input outside any fused form: 6 - x runs (as -x + 6); c / x is
// refused at compile time naming the node (not a plan-verification failure).
TEST(onnx_forms, ConstantFirstSubRunsDivIsRefusedNamingTheNode) {
  for (const char* op : {"Sub", "Div"}) {
    Model m(13);
    m.input("x", {1, 4, 3, 3});
    m.init("six", {}, {6.f});
    m.node("Relu", {"x"}, "r");
    m.node(op, {"six", "r"}, "y", "const_first");
    m.output("y");
    const ir::Graph g = m.import();
    compiler::CompileOptions co;
    if (std::string(op) == "Div") {
      try {
        compiler::compile(g, co);
        ADD_FAILURE() << "Div(c, x) compiled";
      } catch (const Error& e) {
        EXPECT_EQ(int(e.category()), int(ErrorCategory::Unsupported)) << e.what();
        EXPECT_NE(e.message().find("'const_first' (Div)"), std::string::npos) << e.message();
      }
      continue;
    }
    const plan::Plan plan = compiler::compile(g, co).plan;
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = 1;
    eo.log_config = false;
    auto e = rt::Engine::create(plan, eo);
    const Tensor x = random({1, 4, 3, 3}, 31);
    auto ctx = e->create_context();
    ctx->set_input("x", rt::ConstTensorView(x));
    ctx->run();
    const auto got = ctx->output(g.outputs[0]);
    for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], 6.f - std::max(x.data[i], 0.f)) << i;
  }
}
