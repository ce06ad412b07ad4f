// Malformed and unsupported ONNX input: every failure is a vilrt::Error with the right category
// and a message naming what is wrong (all offending nodes at once). Models are built here with the
// ONNX protobuf classes.
#include <gtest/gtest.h>

#include <fstream>

#include <onnx/onnx_pb.h>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/executor.h"

namespace fs = std::filesystem;
using namespace vilrt;
namespace vo = vilrt::onnx;

namespace {

struct Builder {
  ::onnx::ModelProto m;
  explicit Builder(int opset = 13) {
    m.set_ir_version(7);
    m.set_producer_name("test");
    auto* o = m.add_opset_import();
    o->set_domain("");
    o->set_version(opset);
    m.mutable_graph()->set_name("g");
  }
  ::onnx::GraphProto& g() { return *m.mutable_graph(); }
  // dims: -1 = symbolic "N"
  void input(const std::string& name, const std::vector<int64_t>& dims, int dtype = 1) {
    auto* vi = g().add_input();
    vi->set_name(name);
    auto* tt = vi->mutable_type()->mutable_tensor_type();
    tt->set_elem_type(dtype);
    for (int64_t d : dims) {
      auto* dim = tt->mutable_shape()->add_dim();
      if (d < 0) dim->set_dim_param("N"); else dim->set_dim_value(d);
    }
  }
  void output(const std::string& name) {
    auto* vi = g().add_output();
    vi->set_name(name);
    vi->mutable_type()->mutable_tensor_type()->set_elem_type(1);
  }
  ::onnx::TensorProto* init(const std::string& name, const std::vector<int64_t>& dims, const std::vector<float>& v) {
    auto* t = g().add_initializer();
    t->set_name(name);
    t->set_data_type(1);
    for (int64_t d : dims) t->add_dims(d);
    for (float x : v) t->add_float_data(x);
    return t;
  }
  ::onnx::NodeProto* node(const std::string& op, std::vector<std::string> ins, std::vector<std::string> outs,
                          const std::string& name) {
    auto* n = g().add_node();
    n->set_op_type(op);
    n->set_name(name);
    for (auto& i : ins) n->add_input(i);
    for (auto& o : outs) n->add_output(o);
    return n;
  }
  static void attr_s(::onnx::NodeProto* n, const std::string& k, const std::string& v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::STRING);
    a->set_s(v);
  }
  static void attr_i(::onnx::NodeProto* n, const std::string& k, int64_t v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::INT);
    a->set_i(v);
  }
  static void attr_ints(::onnx::NodeProto* n, const std::string& k, const std::vector<int64_t>& v) {
    auto* a = n->add_attribute();
    a->set_name(k);
    a->set_type(::onnx::AttributeProto::INTS);
    for (int64_t x : v) a->add_ints(x);
  }
  std::string bytes() const { return m.SerializeAsString(); }
};

std::span<const uint8_t> span_of(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

// A 1x2x4x4 -> 1x3x4x4 Conv (3x3, pad 1) + Relu model.
Builder conv_model() {
  Builder b;
  b.input("x", {1, 2, 4, 4});
  std::vector<float> w(3 * 2 * 3 * 3);
  for (size_t i = 0; i < w.size(); ++i) w[i] = float(int(i % 7) - 3) * 0.25f;
  b.init("conv.weight", {3, 2, 3, 3}, w);
  b.init("conv.bias", {3}, {0.5f, -0.25f, 0.f});
  auto* c = b.node("Conv", {"x", "conv.weight", "conv.bias"}, {"c"}, "conv0");
  Builder::attr_ints(c, "pads", {1, 1, 1, 1});
  b.node("Relu", {"c"}, {"y"}, "relu0");
  b.output("y");
  return b;
}

// Runs f, expects a vilrt::Error of category cat, returns its message.
template <typename F>
std::string error_of(F f, ErrorCategory cat) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(int(e.category()), int(cat)) << e.what();
    return e.message();
  }
  ADD_FAILURE() << "no error thrown";
  return {};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::path(VILRT_BINARY_DIR) / "onnx_test_tmp" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary);
  f.write(s.data(), std::streamsize(s.size()));
}

}  // namespace

TEST(onnx_errors, ValidModelImportsAndRuns) {
  const std::string bytes = conv_model().bytes();
  const ir::Graph g = vo::import_onnx_bytes(span_of(bytes), "conv.onnx");
  ASSERT_EQ(g.nodes.size(), 2u);
  EXPECT_TRUE(g.is_weight("conv.weight"));  // initializer names are kept
  // Independent check of one output element: the centre pixel of channel 0 is a plain 3x3 dot.
  Tensor x(Shape{1, 2, 4, 4});
  fill_uniform(x, 7, -1.f, 1.f);
  const auto out = ref::Executor(g).run({{"x", x}});
  const Tensor& y = out.at("y");
  ASSERT_EQ(y.shape, (Shape{1, 3, 4, 4}));
  double acc = 0.5;
  for (int c = 0; c < 2; ++c)
    for (int ky = 0; ky < 3; ++ky)
      for (int kx = 0; kx < 3; ++kx) {
        const int i = (c * 3 + ky) * 3 + kx;
        acc += double(float(int(i % 7) - 3) * 0.25f) * x.data[size_t((c * 4 + 1 + ky - 1) * 4 + 1 + kx - 1)];
      }
  EXPECT_NEAR(y.data[1 * 4 + 1], std::max(acc, 0.0), 1e-5);
}

TEST(onnx_errors, NotOnnx) {
  const std::string text = "this is a text file, not a model\n";
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(text), "notes.txt"); }, ErrorCategory::InvalidModel);
  EXPECT_NE(msg.find("notes.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not"), std::string::npos) << msg;
  EXPECT_FALSE(vo::looks_like_onnx(span_of(text)));
  const std::string empty;
  error_of([&] { vo::import_onnx_bytes(span_of(empty), "empty.onnx"); }, ErrorCategory::InvalidModel);
}

TEST(onnx_errors, VgraphIsNotOnnx) {
  ir::Graph g;
  g.add_input("x", {1, 2});
  g.add_output(g.add_node(ir::OpType::Relu, "r", {"x"}));
  ir::verify(g);
  const auto bytes = ir::serialize(g);
  const auto msg = error_of([&] { vo::import_onnx_bytes(bytes, "m.vgraph"); }, ErrorCategory::InvalidModel);
  EXPECT_NE(msg.find("vgraph"), std::string::npos) << msg;
  EXPECT_FALSE(vo::looks_like_onnx(bytes));
}

TEST(onnx_errors, Truncated) {
  const std::string bytes = conv_model().bytes();
  EXPECT_TRUE(vo::looks_like_onnx(span_of(bytes)));
  int errors = 0;
  for (size_t cut : {bytes.size() / 4, bytes.size() / 2, bytes.size() - 3}) {
    const std::string part = bytes.substr(0, cut);
    const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(part), "cut.onnx"); }, ErrorCategory::InvalidModel);
    EXPECT_NE(msg.find("cut.onnx"), std::string::npos) << msg;
    errors += !msg.empty();
  }
  EXPECT_EQ(errors, 3);
}

TEST(onnx_errors, MissingFile) {
  const auto msg = error_of([] { vo::import_onnx("/nonexistent/dir/model.onnx"); }, ErrorCategory::Io);
  EXPECT_NE(msg.find("model.onnx"), std::string::npos) << msg;
  EXPECT_FALSE(vo::is_onnx_file("/nonexistent/dir/model.onnx"));
}

TEST(onnx_errors, ExternalData) {
  Builder b = conv_model();
  // Move the weight into weights.bin.
  auto* w = b.g().mutable_initializer(0);
  std::string raw;
  for (float v : w->float_data()) raw.append(reinterpret_cast<const char*>(&v), sizeof v);
  w->clear_float_data();
  w->set_data_location(::onnx::TensorProto::EXTERNAL);
  auto* kv = w->add_external_data();
  kv->set_key("location");
  kv->set_value("weights.bin");
  const fs::path dir = temp_dir("external");
  write(dir / "model.onnx", b.bytes());
  EXPECT_TRUE(vo::is_onnx_file(dir / "model.onnx"));

  auto msg = error_of([&] { vo::import_onnx(dir / "model.onnx"); }, ErrorCategory::Io);
  EXPECT_NE(msg.find("weights.bin"), std::string::npos) << msg;
  EXPECT_NE(msg.find("conv.weight"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;

  write(dir / "weights.bin", raw.substr(0, raw.size() - 8));  // short file
  error_of([&] { vo::import_onnx(dir / "model.onnx"); }, ErrorCategory::InvalidModel);

  write(dir / "weights.bin", raw);
  const ir::Graph ext = vo::import_onnx(dir / "model.onnx");
  const ir::Graph inl = vo::import_onnx_bytes(span_of(conv_model().bytes()));
  EXPECT_EQ(ext.weights.at("conv.weight").data, inl.weights.at("conv.weight").data);
  // From bytes there is no directory to look in.
  msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "mem"); }, ErrorCategory::Io);
  EXPECT_NE(msg.find("external_data_dir"), std::string::npos) << msg;
}

TEST(onnx_errors, AllUnsupportedNodesListed) {
  Builder b;
  b.input("x", {1, 3, 8, 8});
  b.node("Relu", {"x"}, {"a"}, "relu0");
  b.node("LeakyRelu", {"a"}, {"b"}, "leaky1");
  b.node("MaxPool", {"b"}, {"c"}, "pool2");   // consumes a failed node: still listed (static check)
  b.node("Relu", {"c"}, {"d"}, "relu3");      // supported, skipped silently
  b.node("Tanh", {"d"}, {"e"}, "tanh4");
  b.output("e");
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "m.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("node 1 'leaky1' (LeakyRelu): op type 'LeakyRelu' is not supported"), std::string::npos) << msg;
  EXPECT_NE(msg.find("node 2 'pool2' (MaxPool)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("node 4 'tanh4' (Tanh)"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("relu3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3 node(s)"), std::string::npos) << msg;
}

TEST(onnx_errors, UnsupportedAttributes) {
  Builder b = conv_model();
  Builder::attr_s(b.g().mutable_node(0), "auto_pad", "SAME_UPPER");
  auto* r = b.node("Resize", {"y", "", "sc"}, {"z"}, "resize2");
  Builder::attr_s(r, "mode", "cubic");
  b.init("sc", {4}, {1, 1, 2, 2});
  auto* u = b.node("Relu", {"z"}, {"q"}, "relu3");
  Builder::attr_s(u, "bogus", "1");
  b.g().clear_output();
  b.output("q");
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "m.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("node 0 'conv0' (Conv): attribute 'auto_pad' = 'SAME_UPPER' is not supported"), std::string::npos) << msg;
  EXPECT_NE(msg.find("node 2 'resize2' (Resize): attribute 'mode' = 'cubic' is not supported"), std::string::npos) << msg;
  EXPECT_NE(msg.find("node 3 'relu3' (Relu): attribute 'bogus' is not supported"), std::string::npos) << msg;
}

TEST(onnx_errors, DynamicDimension) {
  Builder b = conv_model();
  b.g().clear_input();
  b.input("x", {-1, 2, 4, 4});
  const std::string bytes = b.bytes();
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(bytes), "dyn.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("graph input 'x': dim 0 is dynamic ('N')"), std::string::npos) << msg;
  vo::ImportOptions o;
  o.input_shapes = vo::parse_shapes("x:1x2x4x4");
  const ir::Graph g = vo::import_onnx_bytes(span_of(bytes), "dyn.onnx", o);
  EXPECT_EQ(g.inputs.at(0).shape, (Shape{1, 2, 4, 4}));
  o.input_shapes = {{"nope", {1}}};
  error_of([&] { vo::import_onnx_bytes(span_of(bytes), "dyn.onnx", o); }, ErrorCategory::InvalidArgument);
  o.input_shapes = {{"x", {1, 2, 4}}};
  error_of([&] { vo::import_onnx_bytes(span_of(bytes), "dyn.onnx", o); }, ErrorCategory::InvalidArgument);
}

TEST(onnx_errors, WrongDtype) {
  Builder b = conv_model();
  auto* w = b.g().mutable_initializer(0);
  const int n = w->float_data_size();
  w->clear_float_data();
  w->set_data_type(3);  // int8
  for (int i = 0; i < n; ++i) w->add_int32_data(i % 5);
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "m.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("node 0 'conv0' (Conv): input 1 'conv.weight' is a int8 tensor"), std::string::npos) << msg;

  Builder b2 = conv_model();
  b2.g().clear_input();
  b2.input("x", {1, 2, 4, 4}, 7);  // int64 graph input
  const auto msg2 = error_of([&] { vo::import_onnx_bytes(span_of(b2.bytes()), "m.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg2.find("graph input 'x': dtype int64"), std::string::npos) << msg2;
}

TEST(onnx_errors, BadOpsetAndDomain) {
  Builder old(9);
  old.input("x", {1});
  old.node("Relu", {"x"}, {"y"}, "r");
  old.output("y");
  auto msg = error_of([&] { vo::import_onnx_bytes(span_of(old.bytes()), "old.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("opset 9"), std::string::npos) << msg;

  Builder b;
  b.input("x", {1, 4});
  b.node("FusedGemm", {"x"}, {"y"}, "custom0")->set_domain("com.microsoft");
  b.output("y");
  msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "c.onnx"); }, ErrorCategory::Unsupported);
  EXPECT_NE(msg.find("node 0 'custom0' (FusedGemm): op domain 'com.microsoft'"), std::string::npos) << msg;
}

TEST(onnx_errors, ShapeMismatchNamesNode) {
  Builder b = conv_model();
  b.g().clear_input();
  b.input("x", {1, 5, 4, 4});  // 5 channels, weight expects 2
  const auto msg = error_of([&] { vo::import_onnx_bytes(span_of(b.bytes()), "m.onnx"); }, ErrorCategory::InvalidModel);
  EXPECT_NE(msg.find("node 0 'conv0' (Conv)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("channels"), std::string::npos) << msg;
}

TEST(onnx_errors, OutputAliasAndShapeFolding) {
  // y = Reshape(Identity(x), Concat(Shape(x)[0:1], [-1])): the shape chain folds to constants.
  Builder b;
  b.input("x", {2, 3, 5});
  b.node("Identity", {"x"}, {"xi"}, "id0");
  b.node("Shape", {"xi"}, {"s"}, "shape1");
  b.node("Gather", {"s", "zero"}, {"s0"}, "gather2");
  b.init("zero", {}, {})->set_data_type(7);
  b.g().mutable_initializer(0)->add_int64_data(0);
  b.node("Unsqueeze", {"s0", "ax"}, {"s0u"}, "unsq3");
  b.init("ax", {1}, {})->set_data_type(7);
  b.g().mutable_initializer(1)->add_int64_data(0);
  b.node("Concat", {"s0u", "m1"}, {"target"}, "concat4");
  b.init("m1", {1}, {})->set_data_type(7);
  b.g().mutable_initializer(2)->add_int64_data(-1);
  b.node("Reshape", {"xi", "target"}, {"y"}, "reshape5");
  b.node("Identity", {"x"}, {"x_copy"}, "id6");
  b.output("y");
  b.output("x_copy");
  Builder::attr_i(b.g().mutable_node(4), "axis", 0);
  const ir::Graph g = vo::import_onnx_bytes(span_of(b.bytes()), "chain.onnx");
  ASSERT_EQ(g.outputs, (std::vector<std::string>{"y", "x_copy"}));
  // Only data ops remain: one Reshape and one Identity for the aliased output.
  std::map<std::string, int> ops;
  for (const auto& n : g.nodes) ++ops[ir::op_name(n.op)];
  EXPECT_EQ(ops, (std::map<std::string, int>{{"Identity", 1}, {"Reshape", 1}}));
  EXPECT_EQ(g.shape_of("y"), (Shape{2, 15}));
  Tensor x(Shape{2, 3, 5});
  fill_uniform(x, 3, -1.f, 1.f);
  const auto out = ref::Executor(g).run({{"x", x}});
  EXPECT_EQ(out.at("y").data, x.data);  // Reshape keeps the element order
  EXPECT_EQ(out.at("x_copy").data, x.data);
}

TEST(onnx_errors, ParseShapes) {
  const auto s = vo::parse_shapes("rgb:1x3x96x320,geo:1x3x96x320");
  EXPECT_EQ(s.at("rgb"), (Shape{1, 3, 96, 320}));
  EXPECT_EQ(s.at("geo"), (Shape{1, 3, 96, 320}));
  error_of([] { vo::parse_shapes("rgb"); }, ErrorCategory::InvalidArgument);
  error_of([] { vo::parse_shapes("rgb:1xx3"); }, ErrorCategory::InvalidArgument);
  error_of([] { vo::parse_shapes("rgb:0x3"); }, ErrorCategory::InvalidArgument);
}

TEST(onnx_errors, SupportedOpsCoverTheIssueList) {
  const auto ops = vo::supported_ops();
  for (const char* op : {"Conv", "BatchNormalization", "Relu", "HardSigmoid", "HardSwish", "Sigmoid", "Erf", "Add", "Sub",
                         "Mul", "Div", "Pow", "Sqrt", "ReduceMean", "GlobalAveragePool", "Flatten", "Gemm", "MatMul",
                         "Softmax", "Reshape", "Transpose", "Slice", "Squeeze", "Unsqueeze", "Concat", "Resize",
                         "Constant", "Identity", "Dropout", "LayerNormalization", "Shape", "Gather", "Cast",
                         "ConstantOfShape"})
    EXPECT_NE(std::find(ops.begin(), ops.end(), op), ops.end()) << op;
  // Every supported op has a row in docs/onnx.md's support table.
  std::ifstream f(fs::path(VILRT_SOURCE_DIR) / "docs" / "onnx.md");
  const std::string doc((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (const auto& op : ops) EXPECT_NE(doc.find("| " + op + " |"), std::string::npos) << op << " is not documented";
}
