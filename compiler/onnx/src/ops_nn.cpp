// Importers of compute ops: convolution, normalisation, dense, activations, elementwise, reductions.
#include <algorithm>
#include <cmath>

#include <onnx/onnx_pb.h>

#include "ops.h"

namespace vilrt::onnx::detail {

using ir::OpType;

int64_t normalize_axis(int64_t axis, int64_t rank, const char* what) {
  const int64_t a = axis < 0 ? axis + rank : axis;
  if (a < 0 || a >= rank) invalid("{} {} is out of range for rank {}", what, axis, rank);
  return a;
}

std::string scalar_weight(NodeCtx& n, float v, const std::string& suffix) {
  const std::string nm = n.ctx.fresh(n.name + "/" + suffix);
  n.ctx.graph().add_weight(nm, Tensor(Shape{}, std::vector<float>{v}));
  return nm;
}

// ---- Conv ----

void check_conv(const NodeCtx& n) {
  const std::string ap = n.attr_string("auto_pad", "NOTSET");
  if (ap != "NOTSET" && ap != "VALID")
    unsupported("attribute 'auto_pad' = '{}' is not supported (export with explicit pads: NOTSET or VALID)", ap);
  constexpr int64_t kMax = int64_t(1) << 24;
  const int64_t group = n.attr_int("group", 1);
  if (group < 1 || group > kMax) invalid("attribute 'group' = {} is out of range", group);
  for (const char* a : {"strides", "pads", "dilations", "kernel_shape"})
    for (int64_t v : n.attr_ints(a))
      if (v < 0 || v > kMax) invalid("attribute '{}' has value {} out of range", a, v);
}

void import_conv(NodeCtx& n) {
  const std::string x = n.data(0), w = n.data(1);
  const size_t rank = n.shape(0).size();
  if (rank != 3 && rank != 4)
    unsupported("input 0 has rank {} (shape {}): only 1-D and 2-D convolutions are supported", rank, shape_str(n.shape(0)));
  ir::Attrs a;
  a["group"] = n.attr_int("group", 1);
  if (n.has_attr("strides")) a["strides"] = n.attr_ints("strides");
  if (n.has_attr("dilations")) a["dilations"] = n.attr_ints("dilations");
  if (n.has_attr("pads") && n.attr_string("auto_pad", "NOTSET") == "NOTSET") a["pads"] = n.attr_ints("pads");
  if (n.has_attr("kernel_shape")) a["kernel_shape"] = n.attr_ints("kernel_shape");
  std::vector<std::string> ins{x, w};
  if (n.has_input(2)) ins.push_back(n.data(2));
  n.emit(OpType::Conv, ins, a);
}

// ---- BatchNormalization ----

void check_batchnorm(const NodeCtx& n) {
  if (n.attr_int("training_mode", 0) != 0)
    unsupported("attribute 'training_mode' = {} is not supported (export the model in eval mode)", n.attr_int("training_mode", 0));
  for (size_t k = 1; k < n.num_outputs(); ++k)
    if (n.output_used(k))
      unsupported("output {} '{}' (running statistics) exists only in training mode", k, n.output(k));
  if (n.attr_int("spatial", 1) != 1) unsupported("attribute 'spatial' = 0 is not supported");
}

void import_batchnorm(NodeCtx& n) {
  if (n.shape(0).size() < 2) invalid("input 0 has rank {}, BatchNormalization needs rank >= 2", n.shape(0).size());
  std::vector<std::string> ins;
  for (size_t k = 0; k < 5; ++k) ins.push_back(n.data(k));
  n.emit(OpType::BatchNorm, ins, {{"epsilon", n.attr_float("epsilon", 1e-5f)}});
}

// ---- Gemm / MatMul ----

void import_gemm(NodeCtx& n) {
  ir::Attrs a;
  a["alpha"] = n.attr_float("alpha", 1.f);
  a["beta"] = n.attr_float("beta", 1.f);
  a["transA"] = int64_t(0);
  a["transB"] = n.attr_int("transB", 0);
  std::string x = n.data(0);
  if (n.attr_int("transA", 0) != 0) {
    // transA (onnxoptimizer's fuse_transpose_into_gemm writes it): A is transposed explicitly, as a
    // Reshape when one of its dims is 1, so that the lowering and the block matchers see a plain Gemm
    const Shape& s = n.shape(0);
    if (s.size() != 2) invalid("input 0 has rank {} (shape {}); Gemm needs 2-D A", s.size(), shape_str(s));
    if (s[0] == 1 || s[1] == 1)
      x = n.emit(OpType::Reshape, {x}, {{"shape", std::vector<int64_t>{s[1], s[0]}}}, -1, "a_t");
    else
      x = n.emit(OpType::Transpose, {x}, {{"perm", std::vector<int64_t>{1, 0}}}, -1, "a_t");
  }
  std::vector<std::string> ins{x, n.data(1)};
  if (n.has_input(2) && n.attr_float("beta", 1.f) != 0.f) ins.push_back(n.data(2));
  n.emit(OpType::Gemm, ins, a);
}

void import_matmul(NodeCtx& n) { n.emit(OpType::MatMul, {n.data(0), n.data(1)}); }

// ---- elementwise ----

namespace {

// The IR op the op table maps ONNX `op` to, among ops with `flag` (ir/include/vilrt/ir/ops.def).
std::optional<OpType> ir_op_for(const std::string& op, unsigned flag) {
  for (const auto& s : ir::all_ops())
    if ((s.flags & flag) && s.onnx && op == s.onnx) return s.type;
  return std::nullopt;
}

// The IR op's attributes: the ONNX node's value where given, else the op table's default.
ir::Attrs ir_attrs(const NodeCtx& n, OpType t) {
  ir::Attrs a;
  for (const auto& spec : ir::op_schema(t).attrs) {
    if (!n.has_attr(spec.name)) {
      if (spec.def) a[spec.name] = *spec.def;
      continue;
    }
    switch (spec.kind) {
      case ir::AttrKind::Float: a[spec.name] = n.attr_float(spec.name, 0.f); break;
      case ir::AttrKind::Int: a[spec.name] = n.attr_int(spec.name, 0); break;
      case ir::AttrKind::String: a[spec.name] = n.attr_string(spec.name, ""); break;
      default: unsupported("attribute '{}' of kind {} on an element-wise op", spec.name, ir::to_string(spec.kind));
    }
  }
  return a;
}

}  // namespace

void import_unary(NodeCtx& n) {
  const std::string& op = n.op();
  if (n.is_const(0) && op != "HardSigmoid" && op != "HardSwish") {
    n.set_const(0, unary(op, n.constant(0)));
    return;
  }
  if (const auto t = ir_op_for(op, ir::kUnary)) {
    n.emit(*t, {n.data(0)}, ir_attrs(n, *t));
    return;
  }
  if (op == "Neg") n.emit(OpType::Mul, {n.data(0), scalar_weight(n, -1.f, "minus_one")});
  else if (op == "Reciprocal") n.emit(OpType::Div, {scalar_weight(n, 1.f, "one"), n.data(0)});
  else unsupported("{} is only supported on constants (shape computations); here input 0 depends on the graph inputs", op);
}

void import_binary(NodeCtx& n) {
  const std::string& op = n.op();
  if (n.all_inputs_const()) {
    if (n.num_inputs() != 2) unsupported("{} with {} inputs (only 2 are supported)", op, n.num_inputs());
    n.set_const(0, binary(op, n.constant(0), n.constant(1)));
    return;
  }
  const auto bt = ir_op_for(op, ir::kBinary);
  if (!bt) unsupported("{} is only supported on constants (shape computations); here an input depends on the graph inputs", op);
  const OpType t = *bt;
  n.emit(t, {n.data(0), n.data(1, t == OpType::Pow)});
}

// ---- Clip ----

// Clip(x, lo, hi) with constant bounds (inputs 1 and 2 from opset 11; attributes 'min' / 'max' in
// the opset 6-10 form): Relu for [0, inf); else hi > lo finite as (hi - lo) * HardSigmoid(x;
// 1 / (hi - lo), -lo / (hi - lo)) + lo (ReLU6: 6 * HardSigmoid(x; 1/6, 0)); one-sided bounds by Relu.
void import_clip(NodeCtx& n) {
  auto bound = [&](size_t k, const char* attr, float def) {
    if (n.has_input(k)) {
      if (!n.is_const(k)) unsupported("input {} (the {} bound) depends on the graph inputs; only constant bounds are supported", k, attr);
      const auto v = n.const_floats(k);
      if (v.size() != 1) invalid("input {} (the {} bound) has {} values, expected 1", k, attr, v.size());
      return v[0];
    }
    return n.has_attr(attr) ? n.attr_float(attr, def) : def;
  };
  const float lo = bound(1, "min", -INFINITY), hi = bound(2, "max", INFINITY);
  if (std::isnan(lo) || std::isnan(hi)) invalid("a bound is NaN (min {}, max {})", lo, hi);
  if (hi < lo) invalid("max {} is below min {}", hi, lo);
  if (n.is_const(0)) {
    Const c = n.constant(0);
    if (!is_float_dtype(c.dtype)) unsupported("integer Clip of a constant is not supported");
    for (auto& v : c.f) v = std::min(std::max(v, lo), hi);
    n.set_const(0, std::move(c));
    return;
  }
  const std::string x = n.data(0);
  if (lo == -INFINITY && hi == INFINITY) {
    n.alias(0, 0);
    return;
  }
  if (lo == 0.f && hi == INFINITY) {
    n.emit(OpType::Relu, {x});
    return;
  }
  if (std::isfinite(lo) && std::isfinite(hi)) {
    if (hi == lo) unsupported("min = max = {} (a constant output) is not supported", lo);
    const float r = hi - lo;
    const std::string h = n.emit(OpType::HardSigmoid, {x}, {{"alpha", 1.f / r}, {"beta", -lo / r}}, -1, "hardsigmoid");
    if (lo == 0.f) {
      n.emit(OpType::Mul, {h, scalar_weight(n, r, "range")});
      return;
    }
    const std::string m = n.emit(OpType::Mul, {h, scalar_weight(n, r, "range")}, {}, -1, "scaled");
    n.emit(OpType::Add, {m, scalar_weight(n, lo, "min")});
    return;
  }
  if (std::isfinite(lo)) {  // max(x, lo) = relu(x - lo) + lo
    const std::string s = n.emit(OpType::Add, {x, scalar_weight(n, -lo, "minus_min")}, {}, -1, "shift");
    const std::string r = n.emit(OpType::Relu, {s}, {}, -1, "relu");
    n.emit(OpType::Add, {r, scalar_weight(n, lo, "min")});
    return;
  }
  // min(x, hi) = hi - relu(hi - x)
  const std::string negx = n.emit(OpType::Mul, {x, scalar_weight(n, -1.f, "minus_one")}, {}, -1, "neg");
  const std::string s = n.emit(OpType::Add, {negx, scalar_weight(n, hi, "max")}, {}, -1, "shift");
  const std::string r = n.emit(OpType::Relu, {s}, {}, -1, "relu");
  const std::string nr = n.emit(OpType::Mul, {r, scalar_weight(n, -1.f, "minus_one_2")}, {}, -1, "neg_relu");
  n.emit(OpType::Add, {nr, scalar_weight(n, hi, "max_2")});
}

// ---- reductions ----

void check_reduce_mean(const NodeCtx& n) {
  if (n.attr_int("noop_with_empty_axes", 0) != 0) unsupported("attribute 'noop_with_empty_axes' = 1 is not supported");
}

void import_reduce_mean(NodeCtx& n) {
  ir::Attrs a;
  std::vector<int64_t> axes = n.attr_ints("axes");
  if (n.has_input(1)) axes = n.const_ints(1);
  const int64_t rank = int64_t(n.shape(0).size());
  for (auto& ax : axes) ax = normalize_axis(ax, rank, "axis");
  if (!axes.empty()) a["axes"] = axes;
  a["keepdims"] = n.attr_int("keepdims", 1) != 0 ? int64_t(1) : int64_t(0);
  n.emit(OpType::ReduceMean, {n.data(0)}, a);
}

void import_global_avg_pool(NodeCtx& n) {
  if (n.shape(0).size() < 3) invalid("input 0 has rank {}, GlobalAveragePool needs rank >= 3", n.shape(0).size());
  n.emit(OpType::GlobalAveragePool, {n.data(0)});
}

void import_softmax(NodeCtx& n) {
  const Shape& s = n.shape(0);
  const int64_t rank = int64_t(s.size());
  if (rank == 0) invalid("input 0 is a scalar");
  const int64_t ax = normalize_axis(n.attr_int("axis", n.opset < 13 ? 1 : -1), rank, "attribute 'axis'");
  const std::string x = n.data(0);
  if (n.opset >= 13 || ax == rank - 1) {
    n.emit(OpType::Softmax, {x}, {{"axis", ax}});
    return;
  }
  // Opsets < 13 flatten to 2-D at `axis` and normalise over everything from `axis` on.
  const int64_t outer = numel(Shape(s.begin(), s.begin() + ax)), inner = numel(Shape(s.begin() + ax, s.end()));
  const std::string r = n.emit(OpType::Reshape, {x}, {{"shape", std::vector<int64_t>{outer, inner}}}, -1, "to_2d");
  const std::string sm = n.emit(OpType::Softmax, {r}, {{"axis", int64_t(1)}}, -1, "softmax");
  n.emit(OpType::Reshape, {sm}, {{"shape", std::vector<int64_t>(s.begin(), s.end())}});
}

void check_layernorm(const NodeCtx& n) {
  if (n.attr_int("stash_type", 1) != 1) unsupported("attribute 'stash_type' = {} is not supported (1 = float32)", n.attr_int("stash_type", 1));
  for (size_t k = 1; k < n.num_outputs(); ++k)
    if (n.output_used(k)) unsupported("output {} '{}' (mean / inverse std-dev) is not supported", k, n.output(k));
}

void import_layernorm(NodeCtx& n) {
  const int64_t rank = int64_t(n.shape(0).size());
  const int64_t ax = normalize_axis(n.attr_int("axis", -1), rank, "attribute 'axis'");
  std::vector<std::string> ins{n.data(0), n.data(1)};
  if (n.has_input(2)) ins.push_back(n.data(2));
  n.emit(OpType::LayerNorm, ins, {{"axis", ax}, {"epsilon", n.attr_float("epsilon", 1e-5f)}});
}

// ---- no-ops ----

void check_dropout(const NodeCtx& n) {
  if (n.output_used(1)) unsupported("output 1 '{}' (the mask) is not supported", n.output(1));
}

void import_dropout(NodeCtx& n) {
  if (n.has_input(2)) {
    const auto t = n.const_ints(2);
    if (!t.empty() && t[0] != 0) unsupported("input 2 'training_mode' is true; export the model in eval mode");
  }
  n.alias(0, 0);
}

void import_identity(NodeCtx& n) { n.alias(0, 0); }

}  // namespace vilrt::onnx::detail
