// The op table: one row per op — arity, attributes, shape inference, MACs (fvcore convention).
#include <algorithm>
#include <cmath>
#include <numeric>

#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"

namespace vilrt::ir {
namespace {

using Shapes = std::vector<std::optional<Shape>>;
using K = AttrKind;

[[noreturn]] void bad(const std::string& msg) { throw Error(ErrorCategory::InvalidModel, msg); }

const Shape& in(const Shapes& s, size_t i) {
  if (i >= s.size() || !s[i]) bad(fmt::format("input {} is required", i));
  return *s[i];
}

int64_t norm_axis(int64_t axis, int64_t rank, const char* field) {
  const int64_t a = axis < 0 ? axis + rank : axis;
  if (a < 0 || a >= rank) bad(fmt::format("attribute '{}' = {} is out of range for rank {}", field, axis, rank));
  return a;
}

std::vector<Shape> same_as_input0(const Node&, const Shapes& s) { return {in(s, 0)}; }

std::vector<Shape> infer_conv(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  const Shape& w = in(s, 1);
  if (x.size() != 3 && x.size() != 4) bad(fmt::format("input 0 has rank {}, Conv takes rank 3 (1-D) or 4 (2-D)", x.size()));
  if (w.size() != x.size()) bad(fmt::format("weight rank {} differs from input rank {}", w.size(), x.size()));
  const size_t sp = x.size() - 2;
  const int64_t group = n.attr_int("group", 1);
  if (group < 1) bad(fmt::format("attribute 'group' = {} must be >= 1", group));
  const auto strides = n.attr_ints("strides", std::vector<int64_t>(sp, 1));
  const auto dil = n.attr_ints("dilations", std::vector<int64_t>(sp, 1));
  const auto pads = n.attr_ints("pads", std::vector<int64_t>(2 * sp, 0));
  if (strides.size() != sp) bad(fmt::format("attribute 'strides' has {} values, expected {}", strides.size(), sp));
  if (dil.size() != sp) bad(fmt::format("attribute 'dilations' has {} values, expected {}", dil.size(), sp));
  if (pads.size() != 2 * sp) bad(fmt::format("attribute 'pads' has {} values, expected {}", pads.size(), 2 * sp));
  if (n.has_attr("kernel_shape")) {
    const auto ks = n.attr_ints("kernel_shape");
    if (ks != Shape(w.begin() + 2, w.end()))
      bad(fmt::format("attribute 'kernel_shape' {} does not match weight shape {}", shape_str(ks), shape_str(w)));
  }
  if (x[1] != w[1] * group)
    bad(fmt::format("input has {} channels but weight {} with group {} expects {}", x[1], shape_str(w), group, w[1] * group));
  if (w[0] % group != 0) bad(fmt::format("output channels {} not divisible by group {}", w[0], group));
  if (s.size() > 2 && s[2] && *s[2] != Shape{w[0]})
    bad(fmt::format("bias shape {} should be {}", shape_str(*s[2]), w[0]));
  Shape out{x[0], w[0]};
  for (size_t i = 0; i < sp; ++i) {
    if (strides[i] < 1 || dil[i] < 1) bad("strides and dilations must be >= 1");
    if (pads[i] < 0 || pads[i + sp] < 0) bad("pads must be >= 0");
    const int64_t eff = dil[i] * (w[2 + i] - 1) + 1;
    const int64_t o = (x[2 + i] + pads[i] + pads[i + sp] - eff) / strides[i] + 1;
    if (o < 1) bad(fmt::format("output spatial size {} < 1 (input {}, kernel {})", o, x[2 + i], w[2 + i]));
    out.push_back(o);
  }
  return {out};
}

double macs_conv(const Node&, const Shapes& s, const std::vector<Shape>& o) {
  const Shape& w = *s[1];
  return double(numel(o[0])) * double(numel(Shape(w.begin() + 1, w.end())));
}

std::vector<Shape> infer_bn(const Node&, const Shapes& s) {
  const Shape& x = in(s, 0);
  if (x.size() < 2) bad("input 0 must have rank >= 2");
  for (size_t i = 1; i < 5; ++i)
    if (in(s, i) != Shape{x[1]})
      bad(fmt::format("input {} has shape {}, expected [{}] (channels)", i, shape_str(in(s, i)), x[1]));
  return {x};
}

std::vector<Shape> infer_binary(const Node&, const Shapes& s) { return {broadcast_shapes(in(s, 0), in(s, 1))}; }

std::vector<Shape> infer_gap(const Node&, const Shapes& s) {
  Shape x = in(s, 0);
  if (x.size() < 3) bad("input 0 must have rank >= 3");
  for (size_t i = 2; i < x.size(); ++i) x[i] = 1;
  return {x};
}

std::vector<Shape> infer_reduce_mean(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  std::vector<int64_t> axes = n.attr_ints("axes");
  if (axes.empty()) { axes.resize(x.size()); std::iota(axes.begin(), axes.end(), 0); }
  std::vector<bool> red(x.size(), false);
  for (int64_t a : axes) red[size_t(norm_axis(a, int64_t(x.size()), "axes"))] = true;
  const bool keep = n.attr_int("keepdims", 1) != 0;
  Shape out;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!red[i]) out.push_back(x[i]);
    else if (keep) out.push_back(1);
  }
  return {out};
}

std::vector<Shape> infer_matmul(const Node&, const Shapes& s) {
  Shape a = in(s, 0), b = in(s, 1);
  if (a.empty() || b.empty()) bad("MatMul inputs must have rank >= 1");
  const bool a1 = a.size() == 1, b1 = b.size() == 1;
  if (a1) a.insert(a.begin(), 1);
  if (b1) b.push_back(1);
  const int64_t m = a[a.size() - 2], k = a.back(), k2 = b[b.size() - 2], nn = b.back();
  if (k != k2) bad(fmt::format("inner dimensions differ: {} vs {}", shape_str(in(s, 0)), shape_str(in(s, 1))));
  Shape out = broadcast_shapes(Shape(a.begin(), a.end() - 2), Shape(b.begin(), b.end() - 2));
  if (!a1) out.push_back(m);
  if (!b1) out.push_back(nn);
  return {out};
}

double macs_matmul(const Node&, const Shapes& s, const std::vector<Shape>& o) {
  return double(numel(o[0])) * double(in(s, 0).back());
}

std::vector<Shape> infer_gemm(const Node& n, const Shapes& s) {
  const Shape& a = in(s, 0);
  const Shape& b = in(s, 1);
  if (a.size() != 2 || b.size() != 2) bad("Gemm inputs A and B must have rank 2");
  const bool ta = n.attr_int("transA", 0), tb = n.attr_int("transB", 0);
  const int64_t m = ta ? a[1] : a[0], k = ta ? a[0] : a[1];
  const int64_t kb = tb ? b[1] : b[0], nn = tb ? b[0] : b[1];
  if (k != kb) bad(fmt::format("inner dimensions differ: A {} B {} (transA={}, transB={})", shape_str(a), shape_str(b), ta, tb));
  Shape out{m, nn};
  if (s.size() > 2 && s[2] && broadcast_shapes(*s[2], out) != out)
    bad(fmt::format("C of shape {} does not broadcast to {}", shape_str(*s[2]), shape_str(out)));
  return {out};
}

double macs_gemm(const Node& n, const Shapes& s, const std::vector<Shape>& o) {
  const Shape& a = *s[0];
  return double(numel(o[0])) * double(n.attr_int("transA", 0) ? a[0] : a[1]);
}

std::vector<Shape> infer_softmax(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  norm_axis(n.attr_int("axis", -1), int64_t(x.size()), "axis");
  return {x};
}

std::vector<Shape> infer_layernorm(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  const int64_t ax = norm_axis(n.attr_int("axis", -1), int64_t(x.size()), "axis");
  const Shape norm(x.begin() + ax, x.end());
  for (size_t i = 1; i < 3; ++i)
    if (s.size() > i && s[i] && *s[i] != norm)
      bad(fmt::format("input {} has shape {}, expected {} (normalised dims)", i, shape_str(*s[i]), shape_str(norm)));
  return {x};
}

std::vector<Shape> infer_concat(const Node& n, const Shapes& s) {
  const Shape& x0 = in(s, 0);
  const int64_t ax = norm_axis(n.attr_int("axis", 0), int64_t(x0.size()), "axis");
  Shape out = x0;
  for (size_t i = 1; i < s.size(); ++i) {
    const Shape& xi = in(s, i);
    if (xi.size() != x0.size()) bad(fmt::format("input {} has rank {}, input 0 has rank {}", i, xi.size(), x0.size()));
    for (size_t d = 0; d < x0.size(); ++d)
      if (int64_t(d) != ax && xi[d] != x0[d])
        bad(fmt::format("input {} shape {} differs from input 0 shape {} outside axis {}", i, shape_str(xi), shape_str(x0), ax));
    out[size_t(ax)] += xi[size_t(ax)];
  }
  return {out};
}

std::vector<Shape> infer_reshape(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  if (!n.has_attr("shape")) bad("attribute 'shape' is required");
  Shape t = n.attr_ints("shape");
  int64_t infer_at = -1, known = 1;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] == 0) {
      if (i >= x.size()) bad(fmt::format("attribute 'shape' copies dim {} (0) but input has rank {}", i, x.size()));
      t[i] = x[i];
    }
    if (t[i] == -1) {
      if (infer_at >= 0) bad("attribute 'shape' has more than one -1");
      infer_at = int64_t(i);
    } else if (t[i] < 1) {
      bad(fmt::format("attribute 'shape' has invalid dim {}", t[i]));
    } else {
      known *= t[i];
    }
  }
  if (infer_at >= 0) {
    if (known == 0 || numel(x) % known) bad(fmt::format("cannot reshape {} into {}", shape_str(x), shape_str(n.attr_ints("shape"))));
    t[size_t(infer_at)] = numel(x) / known;
  }
  if (numel(t) != numel(x)) bad(fmt::format("cannot reshape {} ({} elements) into {}", shape_str(x), numel(x), shape_str(t)));
  return {t};
}

std::vector<Shape> infer_transpose(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  std::vector<int64_t> perm = n.attr_ints("perm");
  if (perm.empty()) { perm.resize(x.size()); std::iota(perm.rbegin(), perm.rend(), 0); }
  if (perm.size() != x.size()) bad(fmt::format("attribute 'perm' has {} entries for rank {}", perm.size(), x.size()));
  std::vector<bool> seen(x.size(), false);
  Shape out;
  for (int64_t p : perm) {
    const int64_t a = norm_axis(p, int64_t(x.size()), "perm");
    if (seen[size_t(a)]) bad("attribute 'perm' repeats an axis");
    seen[size_t(a)] = true;
    out.push_back(x[size_t(a)]);
  }
  return {out};
}

}  // namespace

std::vector<SliceDim> slice_dims(const Node& n, const Shape& x) {
  const auto starts = n.attr_ints("starts"), ends = n.attr_ints("ends");
  std::vector<int64_t> axes = n.attr_ints("axes");
  std::vector<int64_t> steps = n.attr_ints("steps");
  if (starts.size() != ends.size()) bad("attributes 'starts' and 'ends' differ in length");
  if (axes.empty()) { axes.resize(starts.size()); std::iota(axes.begin(), axes.end(), 0); }
  if (steps.empty()) steps.assign(starts.size(), 1);
  if (axes.size() != starts.size() || steps.size() != starts.size()) bad("attributes 'axes'/'steps' differ in length from 'starts'");
  std::vector<SliceDim> d(x.size());
  for (size_t i = 0; i < x.size(); ++i) d[i] = {0, 1, x[i]};
  for (size_t i = 0; i < starts.size(); ++i) {
    const int64_t a = norm_axis(axes[i], int64_t(x.size()), "axes");
    const int64_t dim = x[size_t(a)], st = steps[i];
    if (st == 0) bad("attribute 'steps' has a 0");
    int64_t b = starts[i] < 0 ? starts[i] + dim : starts[i];
    int64_t e = ends[i] < 0 ? ends[i] + dim : ends[i];
    if (st > 0) { b = std::clamp<int64_t>(b, 0, dim); e = std::clamp<int64_t>(e, 0, dim); }
    else { b = std::clamp<int64_t>(b, 0, dim - 1); e = std::clamp<int64_t>(e, -1, dim - 1); }
    const int64_t cnt = st > 0 ? std::max<int64_t>(0, (e - b + st - 1) / st) : std::max<int64_t>(0, (b - e + (-st) - 1) / (-st));
    d[size_t(a)] = {b, st, cnt};
  }
  return d;
}

namespace {

std::vector<Shape> infer_slice(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  Shape out;
  for (const auto& d : slice_dims(n, x)) {
    if (d.count < 1) bad("slice selects an empty range");
    out.push_back(d.count);
  }
  return {out};
}

std::vector<Shape> infer_flatten(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  int64_t ax = n.attr_int("axis", 1);
  if (ax < 0) ax += int64_t(x.size());
  if (ax < 0 || ax > int64_t(x.size())) bad(fmt::format("attribute 'axis' out of range for rank {}", x.size()));
  return {Shape{numel(Shape(x.begin(), x.begin() + ax)), numel(Shape(x.begin() + ax, x.end()))}};
}

std::vector<Shape> infer_resize(const Node& n, const Shapes& s) {
  const Shape& x = in(s, 0);
  if (x.size() != 4) bad(fmt::format("input 0 has rank {}, Resize takes rank 4", x.size()));
  const std::string mode = n.attr_string("mode", "linear");
  if (mode != "linear" && mode != "nearest") bad(fmt::format("attribute 'mode' = '{}' (linear or nearest)", mode));
  const std::string ct = n.attr_string("coordinate_transformation_mode", "half_pixel");
  if (ct != "half_pixel" && ct != "pytorch_half_pixel" && ct != "align_corners" && ct != "asymmetric")
    bad(fmt::format("attribute 'coordinate_transformation_mode' = '{}' is not supported", ct));
  Shape out = x;
  if (n.has_attr("sizes")) {
    const auto sz = n.attr_ints("sizes");
    if (sz.size() != 4) bad("attribute 'sizes' must have 4 values");
    if (sz[0] != x[0] || sz[1] != x[1]) bad("Resize may only scale the spatial dims");
    out = sz;
  } else if (n.has_attr("scales")) {
    const auto sc = n.attr_floats("scales");
    if (sc.size() != 4) bad("attribute 'scales' must have 4 values");
    if (sc[0] != 1.f || sc[1] != 1.f) bad("Resize may only scale the spatial dims");
    for (size_t i = 2; i < 4; ++i) out[i] = int64_t(std::floor(double(x[i]) * double(sc[i])));
  } else {
    bad("one of attributes 'sizes' or 'scales' is required");
  }
  for (int64_t d : out) if (d < 1) bad("output size < 1");
  return {out};
}

// ---- compiler-internal ops (created by compiler passes; semantics in the reference kernels) ----

void check_activation(const Node& n, const char* field) { activation_attr(n.op, n.attrs, field); }

void expect_shape(const Shapes& s, size_t i, const Shape& want, const char* what) {
  if (i < s.size() && s[i] && *s[i] != want)
    bad(fmt::format("input {} ({}) has shape {}, expected {}", i, what, shape_str(*s[i]), shape_str(want)));
}

// FusedConv: Conv (inputs X, W, B?) with an epilogue: v = act(conv + bias); with blend inputs
// A, B: v = v * A + (1 - v) * B; with residual R: v += R. Inputs: X W B? R? A? B?.
std::vector<Shape> infer_fused_conv(const Node& n, const Shapes& s) {
  Shapes conv_in(s.begin(), s.begin() + std::min<size_t>(3, s.size()));
  auto out = infer_conv(n, conv_in);
  check_activation(n, "activation");
  const bool ga = s.size() > 4 && s[4], gb = s.size() > 5 && s[5];
  if (ga != gb) bad("blend inputs 4 and 5 must both be given or both be omitted");
  expect_shape(s, 3, out[0], "residual");
  expect_shape(s, 4, out[0], "blend a");
  expect_shape(s, 5, out[0], "blend b");
  return out;
}

const Shape& nchw(const Shapes& s) {
  const Shape& x = in(s, 0);
  if (x.size() != 4) bad(fmt::format("input 0 has rank {}, expected 4 (NCHW)", x.size()));
  return x;
}

// SqueezeExcite: x * gate(W2 act(W1 GAP(x) + B1) + B2); inputs X W1 B1 W2 B2 (1x1 convs).
std::vector<Shape> infer_se(const Node& n, const Shapes& s) {
  const Shape& x = nchw(s);
  const Shape& w1 = in(s, 1);
  if (w1.size() != 4 || w1[1] != x[1] || w1[2] != 1 || w1[3] != 1) bad(fmt::format("W1 shape {} is not [S,{},1,1]", shape_str(w1), x[1]));
  expect_shape(s, 2, {w1[0]}, "B1");
  expect_shape(s, 3, {x[1], w1[0], 1, 1}, "W2");
  expect_shape(s, 4, {x[1]}, "B2");
  check_activation(n, "activation");
  check_activation(n, "gate");
  return {x};
}

// Eca: x * sigmoid(conv1d_over_channels(GAP(x), W[1,1,k], pad)); inputs X W.
std::vector<Shape> infer_eca(const Node& n, const Shapes& s) {
  const Shape& x = nchw(s);
  const Shape& w = in(s, 1);
  if (w.size() != 3 || w[0] != 1 || w[1] != 1) bad(fmt::format("W shape {} is not [1,1,k]", shape_str(w)));
  const int64_t pad = eca_pad(n.attrs, w[2]);
  if (2 * pad != w[2] - 1) bad(fmt::format("attribute 'pad' = {} does not keep the channel count for kernel {}", pad, w[2]));
  return {x};
}

// CoordAttention: y = act(W1 [mean_W(x); mean_H(x)] + B1) (1x1, over H+W positions);
// out = x * sigmoid(WH y_h + BH) * sigmoid(WW y_w + BW); inputs X W1 B1 WH BH WW BW.
std::vector<Shape> infer_ca(const Node& n, const Shapes& s) {
  const Shape& x = nchw(s);
  const Shape& w1 = in(s, 1);
  if (w1.size() != 4 || w1[1] != x[1] || w1[2] != 1 || w1[3] != 1) bad(fmt::format("W1 shape {} is not [M,{},1,1]", shape_str(w1), x[1]));
  const int64_t m = w1[0];
  expect_shape(s, 2, {m}, "B1");
  expect_shape(s, 3, {x[1], m, 1, 1}, "WH");
  expect_shape(s, 4, {x[1]}, "BH");
  expect_shape(s, 5, {x[1], m, 1, 1}, "WW");
  expect_shape(s, 6, {x[1]}, "BW");
  for (size_t i = 1; i < 7; ++i) in(s, i);
  check_activation(n, "activation");
  return {x};
}

// GlobalQueryAttention: one query q (B*d values) over K, V ([B,d,N...]): alpha = softmax_N(scale *
// q.K), out[b,c] = sum_n V[b,c,n] alpha[n]; output [B,d,1]. O(N) memory, never an N x N matrix.
std::vector<Shape> infer_gqa(const Node&, const Shapes& s) {
  const Shape& k = in(s, 1);
  if (k.size() < 3) bad(fmt::format("K has rank {}, expected [B,d,N...]", k.size()));
  if (in(s, 2) != k) bad(fmt::format("V shape {} differs from K shape {}", shape_str(in(s, 2)), shape_str(k)));
  if (numel(in(s, 0)) != k[0] * k[1]) bad(fmt::format("Q shape {} does not hold B*d = {} values", shape_str(in(s, 0)), k[0] * k[1]));
  return {Shape{k[0], k[1], 1}};
}

// GateBlend: s * a + (1 - s) * b with numpy broadcasting; inputs S A B.
std::vector<Shape> infer_gate_blend(const Node&, const Shapes& s) {
  return {broadcast_shapes(broadcast_shapes(in(s, 0), in(s, 1)), in(s, 2))};
}

double macs_se(const Node&, const Shapes& s, const std::vector<Shape>&) {
  return double(numel(*s[0])) + double(numel(*s[1])) + double(numel(*s[3]));
}
double macs_eca(const Node&, const Shapes& s, const std::vector<Shape>&) {
  return double(numel(*s[0])) + double((*s[0])[1] * numel(*s[1]));
}
double macs_ca(const Node&, const Shapes& s, const std::vector<Shape>&) {
  const Shape& x = *s[0];
  const double hw = double(x[2] + x[3]);
  return 2.0 * double(numel(x)) + hw * double(numel(*s[1])) + hw * double(numel(*s[3]));
}
double macs_gqa(const Node&, const Shapes& s, const std::vector<Shape>&) { return 2.0 * double(numel(*s[1])); }

double macs_numel_in(const Node&, const Shapes& s, const std::vector<Shape>&) { return double(numel(*s[0])); }
double macs_bn(const Node&, const Shapes& s, const std::vector<Shape>&) { return 2.0 * double(numel(*s[0])); }
double macs_ln(const Node& n, const Shapes& s, const std::vector<Shape>&) {
  return (n.inputs.size() > 1 ? 5.0 : 4.0) * double(numel(*s[0]));
}
double macs_resize(const Node& n, const Shapes&, const std::vector<Shape>& o) {
  return (n.attr_string("mode", "linear") == "linear" ? 4.0 : 1.0) * double(numel(o[0]));
}

#define VILRT_NO_DEFAULT std::nullopt

std::vector<AttrSpec> attrs_of(OpType op) {
  struct Row { OpType op; AttrSpec spec; };
  static const Row rows[] = {
#define VILRT_ATTR(Op, name, kind, required, def) {OpType::Op, {#name, K::kind, required, std::optional<AttrValue>(def)}},
#include "vilrt/ir/ops.def"
  };
  std::vector<AttrSpec> out;
  for (const Row& r : rows)
    if (r.op == op) out.push_back(r.spec);
  return out;
}

std::vector<OpSchema> make_table() {
  std::vector<OpSchema> t = {
#define VILRT_OP(Id, min_in, max_in, outs, flags, onnx, infer, macs, ref) \
  {OpType::Id, #Id, min_in, max_in, outs, flags, onnx, attrs_of(OpType::Id), infer, macs},
#include "vilrt/ir/ops.def"
  };
  for (size_t i = 0; i < t.size(); ++i)
    if (size_t(t[i].type) != i) throw Error(ErrorCategory::Internal, fmt::format("op table has no row for op #{}", i));
  if (t.size() != size_t(OpType::kCount)) throw Error(ErrorCategory::Internal, "op table size differs from OpType::kCount");
  return t;
}

}  // namespace

const std::vector<OpSchema>& all_ops() {
  static const std::vector<OpSchema> table = make_table();
  return table;
}

const OpSchema& op_schema(OpType t) { return all_ops().at(size_t(t)); }
const char* op_name(OpType t) { return op_schema(t).name; }

std::optional<OpType> op_from_name(std::string_view name) {
  for (const auto& s : all_ops())
    if (name == s.name) return s.type;
  return std::nullopt;
}

bool is_unary_elementwise(OpType t) { return (op_schema(t).flags & kUnary) != 0; }
bool is_binary_elementwise(OpType t) { return (op_schema(t).flags & kBinary) != 0; }

Shape broadcast_shapes(const Shape& a, const Shape& b) {
  const size_t r = std::max(a.size(), b.size());
  Shape out(r);
  for (size_t i = 0; i < r; ++i) {
    const int64_t da = i < r - a.size() ? 1 : a[i - (r - a.size())];
    const int64_t db = i < r - b.size() ? 1 : b[i - (r - b.size())];
    if (da != db && da != 1 && db != 1)
      bad(fmt::format("shapes {} and {} do not broadcast", shape_str(a), shape_str(b)));
    out[i] = da == 1 ? db : da;
  }
  return out;
}

}  // namespace vilrt::ir
