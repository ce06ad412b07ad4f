// Importers of constants, shape computations (folded at import) and data movement.
#include <algorithm>
#include <numeric>

#include <onnx/onnx_pb.h>

#include "ops.h"
#include "proto.h"

namespace vilrt::onnx::detail {

using ir::OpType;

namespace {

Const tensor_attr(const NodeCtx& n, const ::onnx::AttributeProto& a) {
  try {
    return read_tensor(a.t(), n.ctx.external_dir);
  } catch (const Error& e) {
    throw NodeError{e.category(), fmt::format("attribute '{}': {}", a.name(), e.message())};
  }
}

std::vector<int64_t> axes_of(const NodeCtx& n, size_t input) {
  if (n.opset >= 13 || n.has_input(input)) return n.has_input(input) ? n.const_ints(input) : std::vector<int64_t>{};
  return n.attr_ints("axes");
}

// Data tensor -> IR Reshape (or alias when the shape does not change).
void reshape_data(NodeCtx& n, const Shape& out) {
  if (n.shape(0) == out) { n.alias(0, 0); return; }
  n.emit(OpType::Reshape, {n.data(0)}, {{"shape", std::vector<int64_t>(out.begin(), out.end())}});
}

void reshape_any(NodeCtx& n, const Shape& out) {
  if (n.is_const(0)) n.set_const(0, reshape(n.constant(0), out));
  else reshape_data(n, out);
}

}  // namespace

void check_constant(const NodeCtx& n) {
  for (const char* a : {"sparse_value", "value_string", "value_strings"})
    if (n.has_attr(a)) unsupported("attribute '{}' is not supported", a);
  if (n.node.attribute_size() != 1) invalid("Constant needs exactly one value attribute, it has {}", n.node.attribute_size());
}

void import_constant(NodeCtx& n) {
  const auto& a = n.node.attribute(0);
  const std::string& k = a.name();
  if (k == "value") n.set_const(0, tensor_attr(n, a));
  else if (k == "value_float") n.set_const(0, make_floats({}, {n.attr_float("value_float", 0.f)}));
  else if (k == "value_floats") { auto v = n.attr_floats("value_floats"); n.set_const(0, make_floats({int64_t(v.size())}, v)); }
  else if (k == "value_int") n.set_const(0, make_ints({}, {n.attr_int("value_int", 0)}));
  else if (k == "value_ints") { auto v = n.attr_ints("value_ints"); n.set_const(0, make_ints({int64_t(v.size())}, v)); }
  else unsupported("attribute '{}' is not supported", k);
}

void import_shape(NodeCtx& n) {
  const Shape& s = n.shape(0);
  const int64_t r = int64_t(s.size());
  int64_t b = n.attr_int("start", 0), e = n.attr_int("end", r);
  if (b < 0) b += r;
  if (e < 0) e += r;
  b = std::clamp<int64_t>(b, 0, r);
  e = std::clamp<int64_t>(e, 0, r);
  std::vector<int64_t> v;
  for (int64_t k = b; k < e; ++k) v.push_back(s[size_t(k)]);
  n.set_const(0, make_ints({int64_t(v.size())}, v));
}

void import_size(NodeCtx& n) { n.set_const(0, make_ints({}, {numel(n.shape(0))})); }

void import_gather(NodeCtx& n) {
  const int64_t axis = n.attr_int("axis", 0);
  if (n.all_inputs_const()) {
    n.set_const(0, gather(n.constant(0), n.constant(1), axis));
    return;
  }
  // Data gathered by constant indices: x[:, i] -> Slice (+ Reshape dropping the axis).
  const Shape& s = n.shape(0);
  const int64_t ax = normalize_axis(axis, int64_t(s.size()), "attribute 'axis'");
  const Const& idx = n.constant(1);
  const auto iv = n.const_ints(1);
  if (iv.empty()) unsupported("Gather with no indices");
  const int64_t len = s[size_t(ax)];
  std::vector<int64_t> j;
  for (int64_t v : iv) {
    const int64_t w = v < 0 ? v + len : v;
    if (w < 0 || w >= len) invalid("index {} is out of range for dim {} of size {}", v, ax, len);
    j.push_back(w);
  }
  for (size_t k = 1; k < j.size(); ++k)
    if (j[k] != j[k - 1] + 1 || idx.shape.size() != 1)
      unsupported("Gather of a data tensor is supported only for one index or a contiguous ascending 1-D range");
  if (idx.shape.size() > 1) unsupported("Gather of a data tensor with indices of rank {}", idx.shape.size());
  ir::Attrs a{{"starts", std::vector<int64_t>{j.front()}}, {"ends", std::vector<int64_t>{j.back() + 1}},
              {"axes", std::vector<int64_t>{ax}}};
  // the whole axis (index 0 of a dim of size 1): no Slice, the data itself
  const bool whole = j.front() == 0 && j.back() + 1 == len;
  if (!idx.shape.empty()) {
    if (whole) n.alias(0, 0);
    else n.emit(OpType::Slice, {n.data(0)}, a);
    return;
  }
  const std::string sl = whole ? n.data(0) : n.emit(OpType::Slice, {n.data(0)}, a, -1, "slice");
  Shape out = s;
  out.erase(out.begin() + ax);
  n.emit(OpType::Reshape, {sl}, {{"shape", std::vector<int64_t>(out.begin(), out.end())}});
}

void import_cast(NodeCtx& n) {
  const int64_t to = n.attr_int("to", 0);
  if (n.is_const(0)) {
    n.set_const(0, cast(n.constant(0), int32_t(to)));
    return;
  }
  if (to != kFloat)
    unsupported("Cast of a data tensor to {} is not supported (only float32 data flows through the graph)", dtype_name(int32_t(to)));
  n.alias(0, 0);
}

void import_constant_of_shape(NodeCtx& n) {
  const auto dims = n.const_ints(0);
  Const v = make_floats({1}, {0.f});
  if (const auto* a = n.attr("value")) v = tensor_attr(n, *a);
  if (v.size() != 1) invalid("attribute 'value' must hold one element, it holds {}", v.size());
  const int64_t cnt = checked_numel(dims);
  Const r;
  r.dtype = v.dtype;
  r.shape = dims;
  if (is_float_dtype(v.dtype)) r.f.assign(size_t(cnt), v.f[0]); else r.i.assign(size_t(cnt), v.i[0]);
  n.set_const(0, std::move(r));
}

void import_range(NodeCtx& n) {
  const Const &s = n.constant(0), &l = n.constant(1), &d = n.constant(2);
  if (s.size() != 1 || l.size() != 1 || d.size() != 1) invalid("Range inputs must be scalars");
  const double st = s.at(0), li = l.at(0), de = d.at(0);
  if (de == 0) invalid("Range delta is 0");
  const double cnt_d = std::max(0.0, std::ceil((li - st) / de));
  if (!(cnt_d <= double(kMaxConstElements))) unsupported("Range of {} elements", cnt_d);
  const int64_t cnt = int64_t(cnt_d);
  Const r;
  r.dtype = s.dtype;
  r.shape = {cnt};
  for (int64_t k = 0; k < cnt; ++k) {
    if (is_float_dtype(r.dtype)) r.f.push_back(float(st + double(k) * de));
    else r.i.push_back(int64_t(uint64_t(s.at_int(0)) + uint64_t(k) * uint64_t(d.at_int(0))));
  }
  n.set_const(0, std::move(r));
}

void import_where(NodeCtx& n) { n.set_const(0, where(n.constant(0), n.constant(1), n.constant(2))); }

void import_expand(NodeCtx& n) {
  const auto s = n.const_ints(1);
  if (n.is_const(0)) { n.set_const(0, expand(n.constant(0), s)); return; }
  // data (x * y.expand_as(x)): y + zeros of the broadcast shape; the compiler's equivalent-forms
  // pass drops the zeros where the reader broadcasts y anyway
  const Shape out = ir::broadcast_shapes(n.shape(0), Shape(s.begin(), s.end()));
  const std::string z = n.ctx.fresh(n.name + "/zeros");
  n.ctx.graph().add_weight(z, Tensor(out, 0.f));
  n.emit(ir::OpType::Add, {n.data(0), z});
}

void import_concat(NodeCtx& n) {
  if (!n.has_attr("axis")) invalid("attribute 'axis' is required");
  const int64_t axis = n.attr_int("axis", 0);
  if (n.num_inputs() == 0) invalid("Concat has no inputs");
  if (n.all_inputs_const()) {
    std::vector<const Const*> xs;
    for (size_t k = 0; k < n.num_inputs(); ++k) xs.push_back(&n.constant(k));
    n.set_const(0, concat(xs, axis));
    return;
  }
  const int64_t ax = normalize_axis(axis, int64_t(n.shape(0).size()), "attribute 'axis'");
  std::vector<std::string> ins;
  for (size_t k = 0; k < n.num_inputs(); ++k) {
    if (n.shape(k).size() > size_t(ax) && n.shape(k)[size_t(ax)] == 0) continue;  // empty inputs add nothing
    ins.push_back(n.data(k));
  }
  n.emit(OpType::Concat, ins, {{"axis", ax}});
}

void import_reshape(NodeCtx& n) {
  const auto target = n.const_ints(1);
  const bool allowzero = n.attr_int("allowzero", 0) != 0;
  reshape_any(n, resolve_reshape(n.shape(0), target, allowzero));
}

void import_flatten(NodeCtx& n) {
  const Shape& s = n.shape(0);
  int64_t ax = n.attr_int("axis", 1);
  if (ax < 0) ax += int64_t(s.size());
  if (ax < 0 || ax > int64_t(s.size())) invalid("attribute 'axis' = {} is out of range for rank {}", n.attr_int("axis", 1), s.size());
  const Shape out{numel(Shape(s.begin(), s.begin() + ax)), numel(Shape(s.begin() + ax, s.end()))};
  reshape_any(n, out);
}

void import_transpose(NodeCtx& n) {
  std::vector<int64_t> perm = n.attr_ints("perm");
  if (n.is_const(0)) { n.set_const(0, transpose(n.constant(0), perm)); return; }
  ir::Attrs a;
  if (!perm.empty()) a["perm"] = perm;
  n.emit(OpType::Transpose, {n.data(0)}, a);
}

void import_slice(NodeCtx& n) {
  std::vector<int64_t> starts, ends, axes, steps;
  if (n.opset < 10) {
    starts = n.attr_ints("starts");
    ends = n.attr_ints("ends");
    axes = n.attr_ints("axes");
  } else {
    starts = n.const_ints(1);
    ends = n.const_ints(2);
    if (n.has_input(3)) axes = n.const_ints(3);
    if (n.has_input(4)) steps = n.const_ints(4);
  }
  // Exporters write +-INT64_MAX for "to the end"; bounding keeps the index arithmetic exact.
  constexpr int64_t kBig = int64_t(1) << 50;
  for (auto* v : {&starts, &ends, &steps})
    for (auto& x : *v) x = std::clamp(x, -kBig, kBig);
  if (n.is_const(0)) { n.set_const(0, slice(n.constant(0), starts, ends, axes, steps)); return; }
  const int64_t rank = int64_t(n.shape(0).size());
  for (auto& a : axes) a = normalize_axis(a, rank, "axis");
  ir::Attrs a{{"starts", starts}, {"ends", ends}};
  if (!axes.empty()) a["axes"] = axes;
  if (!steps.empty()) a["steps"] = steps;
  n.emit(OpType::Slice, {n.data(0)}, a);
}

void import_split(NodeCtx& n) {
  const Shape& s = n.shape(0);
  const int64_t ax = normalize_axis(n.attr_int("axis", 0), int64_t(s.size()), "attribute 'axis'");
  const int64_t len = s[size_t(ax)];
  const int64_t parts = int64_t(n.num_outputs());
  std::vector<int64_t> split = n.opset >= 13 ? (n.has_input(1) ? n.const_ints(1) : std::vector<int64_t>{}) : n.attr_ints("split");
  if (split.empty()) {
    if (parts < 1) invalid("Split has no outputs");
    const int64_t chunk = (len + parts - 1) / parts;  // the last part may be smaller (opset 18 semantics)
    for (int64_t k = 0, left = len; k < parts; ++k, left -= chunk) split.push_back(std::max<int64_t>(0, std::min(chunk, left)));
  }
  if (int64_t(split.size()) != parts) invalid("split has {} sizes for {} outputs", split.size(), parts);
  int64_t sum = 0;
  for (int64_t v : split) {
    if (v < 0 || v > len) invalid("split size {} is out of range for an axis of {}", v, len);
    sum += v;  // both <= len: no overflow
    if (sum > len) invalid("split sizes add up to more than the axis ({})", len);
  }
  if (sum != len) invalid("split sizes sum to {}, the axis has {}", sum, len);
  int64_t start = 0;
  for (int64_t k = 0; k < parts; ++k) {
    const int64_t end = start + split[size_t(k)];
    if (n.output_used(size_t(k))) {
      if (n.is_const(0)) {
        n.set_const(size_t(k), slice(n.constant(0), {start}, {end}, {ax}, {}));
      } else {
        n.emit(OpType::Slice, {n.data(0)},
               {{"starts", std::vector<int64_t>{start}}, {"ends", std::vector<int64_t>{end}}, {"axes", std::vector<int64_t>{ax}}},
               int(k), fmt::format("part{}", k));
      }
    }
    start = end;
  }
}

void import_squeeze(NodeCtx& n) {
  const Shape& s = n.shape(0);
  std::vector<int64_t> axes = axes_of(n, 1);
  std::vector<bool> drop(s.size(), false);
  if (axes.empty()) {
    for (size_t d = 0; d < s.size(); ++d) drop[d] = s[d] == 1;
  } else {
    for (int64_t a : axes) {
      const int64_t d = normalize_axis(a, int64_t(s.size()), "axis");
      if (s[size_t(d)] != 1) invalid("cannot squeeze axis {} of shape {} (size {} != 1)", a, shape_str(s), s[size_t(d)]);
      drop[size_t(d)] = true;
    }
  }
  Shape out;
  for (size_t d = 0; d < s.size(); ++d)
    if (!drop[d]) out.push_back(s[d]);
  reshape_any(n, out);
}

void import_unsqueeze(NodeCtx& n) {
  const Shape& s = n.shape(0);
  const std::vector<int64_t> axes = axes_of(n, 1);
  if (axes.empty()) invalid("Unsqueeze needs axes");
  const int64_t r = int64_t(s.size() + axes.size());
  std::vector<bool> ins(size_t(r), false);
  for (int64_t a : axes) {
    const int64_t d = normalize_axis(a, r, "axis");
    if (ins[size_t(d)]) invalid("axis {} is repeated", a);
    ins[size_t(d)] = true;
  }
  Shape out;
  size_t k = 0;
  for (int64_t d = 0; d < r; ++d) out.push_back(ins[size_t(d)] ? 1 : s[k++]);
  reshape_any(n, out);
}

// ---- Resize ----

void check_resize(const NodeCtx& n) {
  const std::string mode = n.attr_string("mode", "nearest");
  if (mode != "nearest" && mode != "linear")
    unsupported("attribute 'mode' = '{}' is not supported (nearest, linear)", mode);
  const std::string ct = n.attr_string("coordinate_transformation_mode", "half_pixel");
  if (ct != "half_pixel" && ct != "pytorch_half_pixel" && ct != "align_corners" && ct != "asymmetric")
    unsupported("attribute 'coordinate_transformation_mode' = '{}' is not supported (half_pixel, pytorch_half_pixel, "
                "align_corners, asymmetric)", ct);
  const std::string nm = n.attr_string("nearest_mode", "round_prefer_floor");
  if (nm != "round_prefer_floor" && nm != "round_prefer_ceil" && nm != "floor" && nm != "ceil")
    unsupported("attribute 'nearest_mode' = '{}' is not supported", nm);
  if (n.attr_int("antialias", 0) != 0) unsupported("attribute 'antialias' = 1 is not supported");
  if (n.has_attr("axes")) unsupported("attribute 'axes' is not supported");
}

void import_resize(NodeCtx& n) {
  const Shape& s = n.shape(0);
  if (s.size() != 4) unsupported("input 0 has rank {} (shape {}): only 4-D (NCHW) Resize is supported", s.size(), shape_str(s));
  ir::Attrs a;
  const std::string mode = n.attr_string("mode", "nearest");
  a["mode"] = mode;
  a["coordinate_transformation_mode"] = n.attr_string("coordinate_transformation_mode", "half_pixel");
  if (mode == "nearest") a["nearest_mode"] = n.attr_string("nearest_mode", "round_prefer_floor");
  // Opset 11+: X, roi, scales, sizes (scales may be empty when sizes is given).
  const size_t scales_in = n.opset >= 11 ? 2 : 1;
  std::vector<float> scales;
  if (n.has_input(scales_in)) scales = n.const_floats(scales_in);
  if (!scales.empty()) {
    if (scales.size() != 4) invalid("scales has {} values for a rank-4 input", scales.size());
    if (scales[0] != 1.f || scales[1] != 1.f)
      unsupported("scales {{{}, {}, ...}} resize the batch or channel dims; only H and W may be scaled", scales[0], scales[1]);
    for (float v : scales)
      if (!(v > 0.f) || v > 1e6f) invalid("scale {} is not a positive finite number", v);
    a["scales"] = scales;
  } else if (n.opset >= 11 && n.has_input(3)) {
    const auto sizes = n.const_ints(3);
    if (sizes.size() != 4) invalid("sizes has {} values for a rank-4 input", sizes.size());
    if (sizes[0] != s[0] || sizes[1] != s[1])
      unsupported("sizes {} change the batch or channel dims of {}", shape_str(sizes), shape_str(s));
    a["sizes"] = sizes;
  } else {
    invalid("Resize needs non-empty scales or sizes");
  }
  n.emit(OpType::Resize, {n.data(0)}, a);
}

}  // namespace vilrt::onnx::detail
