#include "context.h"

#include <onnx/onnx_pb.h>

namespace vilrt::onnx::detail {

std::string Context::fresh(const std::string& base) {
  std::string n = base;
  for (int k = 1; used_.count(n); ++k) n = fmt::format("{}_{}", base, k);
  used_.insert(n);
  return n;
}

const Value* Context::find(const std::string& onnx_name) const {
  auto it = values_.find(onnx_name);
  return it == values_.end() ? nullptr : &it->second;
}

void Context::set_data(const std::string& onnx_name, std::string ir_name, Shape shape) {
  Value v;
  v.kind = Value::Data;
  v.ir = std::move(ir_name);
  v.shape = std::move(shape);
  values_[onnx_name] = std::move(v);
}

void Context::set_const(const std::string& onnx_name, Const c) {
  Value v;
  v.kind = Value::Constant;
  v.c = std::make_shared<const Const>(std::move(c));
  values_[onnx_name] = std::move(v);
}

void Context::poison(const std::string& onnx_name) {
  if (onnx_name.empty()) return;
  values_[onnx_name] = Value{};
}

std::string Context::materialize(const std::string& onnx_name, int k, bool int_as_float) {
  auto it = values_.find(onnx_name);
  if (onnx_name.empty() || it == values_.end()) invalid("input {} is missing", k);
  Value& v = it->second;
  if (v.kind == Value::Data) return v.ir;
  if (v.kind == Value::Poisoned) invalid("input {} '{}' comes from a node that failed", k, onnx_name);
  if (!v.ir.empty()) return v.ir;
  const Const& c = *v.c;
  if (!is_float_dtype(c.dtype) && !int_as_float)
    unsupported("input {} '{}' is a {} tensor; only float32 tensors are supported as data or weights", k, onnx_name,
                dtype_name(c.dtype));
  if (c.dtype == kDouble)
    unsupported("input {} '{}' is a float64 tensor; export the model in float32", k, onnx_name);
  // ONNX names are unique and reserved up front, so the ONNX name is free as a weight name.
  v.ir = onnx_name;
  used_.insert(v.ir);
  if (!g_.is_weight(v.ir)) g_.add_weight(v.ir, Tensor(c.shape, c.floats()));
  ir_shapes_[v.ir] = c.shape;
  return v.ir;
}

std::string Context::emit(ir::OpType op, const std::string& name, std::vector<std::string> inputs, ir::Attrs attrs,
                          const std::string& out_onnx) {
  const std::string out = out_onnx.empty() ? fresh(name + "_out") : out_onnx;
  used_.insert(out);
  ir::Node n;
  n.name = name;
  n.op = op;
  n.inputs = std::move(inputs);
  n.outputs = {out};
  n.attrs = std::move(attrs);
  std::vector<std::optional<Shape>> shapes;
  for (const auto& in : n.inputs) {
    if (in.empty()) { shapes.emplace_back(std::nullopt); continue; }
    shapes.emplace_back(ir_shape(in));
  }
  std::vector<Shape> outs;
  try {
    outs = ir::op_schema(op).infer(n, shapes);
  } catch (const Error& e) {
    throw NodeError{ErrorCategory::InvalidModel, fmt::format("as IR {}: {}", ir::op_name(op), e.message())};
  }
  for (int64_t d : outs.at(0))
    if (d < 1) invalid("IR {} would produce an empty tensor {}", ir::op_name(op), shape_str(outs[0]));
  try {
    checked_numel(outs[0], int64_t(1) << 40);
  } catch (const ConstError& e) {
    unsupported("output is too large: {}", e.msg);
  }
  ir_shapes_[out] = outs[0];
  g_.nodes.push_back(std::move(n));
  if (!out_onnx.empty()) set_data(out_onnx, out, outs[0]);
  return out;
}

const Shape& Context::ir_shape(const std::string& ir_name) const {
  auto it = ir_shapes_.find(ir_name);
  if (it == ir_shapes_.end()) {
    auto w = g_.weights.find(ir_name);
    if (w != g_.weights.end()) return w->second.shape;
    for (const auto& in : g_.inputs)
      if (in.name == ir_name) return in.shape;
    throw NodeError{ErrorCategory::Internal, fmt::format("IR tensor '{}' has no shape", ir_name)};
  }
  return it->second;
}

// ---- NodeCtx ----

NodeCtx::NodeCtx(Context& c, const ::onnx::NodeProto& n, size_t i, int o, std::string nm)
    : ctx(c), node(n), index(i), opset(o), name(std::move(nm)) {}

const std::string& NodeCtx::op() const { return node.op_type(); }
size_t NodeCtx::num_inputs() const { return size_t(node.input_size()); }
bool NodeCtx::has_input(size_t k) const { return k < num_inputs() && !node.input(int(k)).empty(); }
const std::string& NodeCtx::input(size_t k) const {
  static const std::string empty;
  return k < num_inputs() ? node.input(int(k)) : empty;
}
size_t NodeCtx::num_outputs() const { return size_t(node.output_size()); }
const std::string& NodeCtx::output(size_t k) const {
  static const std::string empty;
  return k < num_outputs() ? node.output(int(k)) : empty;
}
bool NodeCtx::output_used(size_t k) const { return k < num_outputs() && !node.output(int(k)).empty(); }

const Value& NodeCtx::value(size_t k) const {
  if (!has_input(k)) invalid("input {} is required", k);
  const Value* v = ctx.find(input(k));
  if (!v) invalid("input {} '{}' is not a graph input, an initializer or the output of an earlier node", k, input(k));
  return *v;
}
bool NodeCtx::is_const(size_t k) const { return has_input(k) && value(k).kind == Value::Constant; }
bool NodeCtx::all_inputs_const() const {
  for (size_t k = 0; k < num_inputs(); ++k)
    if (has_input(k) && !is_const(k)) return false;
  return true;
}
const Const& NodeCtx::constant(size_t k) const {
  const Value& v = value(k);
  if (v.kind != Value::Constant)
    unsupported("input {} '{}' must be a constant (an initializer or computable at import time), but it depends on "
                "the graph inputs",
                k, input(k));
  return *v.c;
}
std::vector<int64_t> NodeCtx::const_ints(size_t k) const {
  const Const& c = constant(k);
  if (is_float_dtype(c.dtype)) invalid("input {} '{}' must be an integer tensor, it is {}", k, input(k), dtype_name(c.dtype));
  return c.i;
}
std::vector<float> NodeCtx::const_floats(size_t k) const { return constant(k).floats(); }
const Shape& NodeCtx::shape(size_t k) const {
  const Value& v = value(k);
  return v.kind == Value::Constant ? v.c->shape : v.shape;
}

const ::onnx::AttributeProto* NodeCtx::attr(const char* n) const {
  for (const auto& a : node.attribute())
    if (a.name() == n) return &a;
  return nullptr;
}

namespace {
void expect_type(const ::onnx::AttributeProto& a, ::onnx::AttributeProto::AttributeType t, const char* tn) {
  if (a.type() != t && a.type() != ::onnx::AttributeProto::UNDEFINED)
    invalid("attribute '{}' has type {}, expected {}", a.name(), ::onnx::AttributeProto::AttributeType_Name(a.type()), tn);
}
}  // namespace

int64_t NodeCtx::attr_int(const char* n, int64_t def) const {
  const auto* a = attr(n);
  if (!a) return def;
  expect_type(*a, ::onnx::AttributeProto::INT, "INT");
  return a->i();
}
float NodeCtx::attr_float(const char* n, float def) const {
  const auto* a = attr(n);
  if (!a) return def;
  expect_type(*a, ::onnx::AttributeProto::FLOAT, "FLOAT");
  return a->f();
}
std::string NodeCtx::attr_string(const char* n, const std::string& def) const {
  const auto* a = attr(n);
  if (!a) return def;
  expect_type(*a, ::onnx::AttributeProto::STRING, "STRING");
  return a->s();
}
std::vector<int64_t> NodeCtx::attr_ints(const char* n, std::vector<int64_t> def) const {
  const auto* a = attr(n);
  if (!a) return def;
  expect_type(*a, ::onnx::AttributeProto::INTS, "INTS");
  if (a->ints_size() > 4096) unsupported("attribute '{}' has {} values", n, a->ints_size());
  return {a->ints().begin(), a->ints().end()};
}
std::vector<float> NodeCtx::attr_floats(const char* n) const {
  const auto* a = attr(n);
  if (!a) return {};
  expect_type(*a, ::onnx::AttributeProto::FLOATS, "FLOATS");
  return {a->floats().begin(), a->floats().end()};
}

std::string NodeCtx::emit(ir::OpType op, std::vector<std::string> inputs, ir::Attrs attrs, int out,
                          const std::string& suffix) const {
  const std::string nm = suffix.empty() ? name : name + "/" + suffix;
  return ctx.emit(op, nm, std::move(inputs), std::move(attrs), out < 0 ? std::string() : output(size_t(out)));
}

void NodeCtx::alias(size_t out, size_t in) const {
  const Value& v = value(in);
  if (v.kind == Value::Constant) { ctx.set_const(output(out), *v.c); return; }
  ctx.set_data(output(out), v.ir, v.shape);
}

}  // namespace vilrt::onnx::detail
