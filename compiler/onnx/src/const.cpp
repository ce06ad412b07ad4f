#include "const.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/ir/ops.h"

namespace vilrt::onnx::detail {

const char* dtype_name(int32_t dt) {
  switch (dt) {
    case kFloat: return "float32";
    case kUint8: return "uint8";
    case kInt8: return "int8";
    case kUint16: return "uint16";
    case kInt16: return "int16";
    case kInt32: return "int32";
    case kInt64: return "int64";
    case kString: return "string";
    case kBool: return "bool";
    case kFloat16: return "float16";
    case kDouble: return "float64";
    case kUint32: return "uint32";
    case kUint64: return "uint64";
    case 14: return "complex64";
    case 15: return "complex128";
    case kBFloat16: return "bfloat16";
    default: return "undefined";
  }
}

bool is_float_dtype(int32_t dt) { return dt == kFloat || dt == kDouble; }
bool is_int_dtype(int32_t dt) {
  switch (dt) {
    case kUint8: case kInt8: case kUint16: case kInt16: case kInt32: case kInt64: case kBool:
    case kUint32: case kUint64: return true;
    default: return false;
  }
}

namespace {
[[noreturn]] void err(std::string m) { throw ConstError{std::move(m)}; }

std::vector<int64_t> strides_of(const Shape& s) {
  std::vector<int64_t> st(s.size(), 1);
  for (size_t i = s.size(); i-- > 1;) st[i - 1] = st[i] * s[i];
  return st;
}

// Broadcast strides of `in` against `out` (0 on broadcast dims).
std::vector<int64_t> bstrides(const Shape& in, const Shape& out) {
  std::vector<int64_t> st(out.size(), 0);
  const auto s = strides_of(in);
  const size_t off = out.size() - in.size();
  for (size_t i = 0; i < in.size(); ++i) st[i + off] = in[i] == 1 ? 0 : s[i];
  return st;
}

// ir::broadcast_shapes, with its error turned into this evaluator's ConstError.
Shape bshape(const Shape& a, const Shape& b) {
  try {
    return vilrt::ir::broadcast_shapes(a, b);
  } catch (const vilrt::Error& e) {
    err(e.message());
  }
}

// Calls f(flat_out, offsets...) for every output element.
template <typename F>
void for_each_elem(const Shape& out, const std::vector<std::vector<int64_t>>& st, F f) {
  const int64_t n = checked_numel(out);
  std::vector<int64_t> idx(out.size(), 0);
  std::vector<int64_t> off(st.size(), 0);
  for (int64_t k = 0; k < n; ++k) {
    f(k, off);
    for (size_t d = out.size(); d-- > 0;) {
      ++idx[d];
      for (size_t t = 0; t < st.size(); ++t) off[t] += st[t][d];
      if (idx[d] < out[d]) break;
      for (size_t t = 0; t < st.size(); ++t) off[t] -= st[t][d] * idx[d];
      idx[d] = 0;
    }
  }
}

Const like(const Const& proto, Shape s) {
  Const c;
  c.dtype = proto.dtype;
  c.shape = std::move(s);
  const int64_t n = checked_numel(c.shape);
  if (is_float_dtype(c.dtype)) c.f.resize(size_t(n)); else c.i.resize(size_t(n));
  return c;
}

void copy_elem(Const& dst, size_t di, const Const& src, size_t si) {
  if (is_float_dtype(dst.dtype)) dst.f[di] = src.f[si]; else dst.i[di] = src.i[si];
}

int64_t norm_axis(int64_t a, int64_t rank) {
  const int64_t r = a < 0 ? a + rank : a;
  if (r < 0 || r >= rank) err(fmt::format("axis {} is out of range for rank {}", a, rank));
  return r;
}
}  // namespace

int64_t checked_numel(const Shape& s, int64_t limit) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d < 0) err(fmt::format("shape {} has a negative dimension", shape_str(s)));
    if (d != 0 && n > limit / d) err(fmt::format("shape {} has more than {} elements", shape_str(s), limit));
    n *= d;
  }
  return n;
}

int64_t to_i64(double v) {
  if (!std::isfinite(v) || std::fabs(v) >= 9.2e18) err(fmt::format("value {} does not fit an int64", v));
  return int64_t(v);
}

std::vector<int64_t> Const::ints() const {
  if (!is_float_dtype(dtype)) return i;
  std::vector<int64_t> r;
  for (float v : f) r.push_back(to_i64(v));
  return r;
}

std::vector<float> Const::floats() const {
  if (is_float_dtype(dtype)) return f;
  std::vector<float> r;
  for (int64_t v : i) r.push_back(float(v));
  return r;
}

Const make_ints(Shape shape, std::vector<int64_t> v, int32_t dtype) {
  Const c;
  c.dtype = dtype;
  c.shape = std::move(shape);
  c.i = std::move(v);
  return c;
}

Const make_floats(Shape shape, std::vector<float> v) {
  Const c;
  c.dtype = kFloat;
  c.shape = std::move(shape);
  c.f = std::move(v);
  return c;
}

Const cast(const Const& c, int32_t to) {
  if (!is_float_dtype(to) && !is_int_dtype(to)) err(fmt::format("Cast to {} is not supported", dtype_name(to)));
  Const r;
  r.dtype = to;
  r.shape = c.shape;
  const size_t n = size_t(c.size());
  if (is_float_dtype(to)) {
    r.f.resize(n);
    for (size_t k = 0; k < n; ++k) r.f[k] = float(c.at(k));
  } else {
    r.i.resize(n);
    for (size_t k = 0; k < n; ++k) {
      int64_t v;
      if (is_float_dtype(c.dtype)) {
        const double d = c.f[k];
        v = to_i64(d);
      } else {
        v = c.i[k];
      }
      if (to == kBool) v = v != 0;
      r.i[k] = v;
    }
  }
  return r;
}

Const binary(const std::string& op, const Const& a, const Const& b) {
  const bool cmp = op == "Equal" || op == "Less" || op == "Greater";
  const bool logic = op == "And" || op == "Or";
  const bool fl = is_float_dtype(a.dtype) || is_float_dtype(b.dtype);
  const Shape os = bshape(a.shape, b.shape);
  Const r;
  r.dtype = cmp || logic ? kBool : (fl ? kFloat : a.dtype);
  r.shape = os;
  const int64_t n = checked_numel(os);
  if (is_float_dtype(r.dtype)) r.f.resize(size_t(n)); else r.i.resize(size_t(n));
  const auto sa = bstrides(a.shape, os), sb = bstrides(b.shape, os);
  for_each_elem(os, {sa, sb}, [&](int64_t k, const std::vector<int64_t>& off) {
    if (fl) {
      const double x = a.at(size_t(off[0])), y = b.at(size_t(off[1]));
      double v;
      if (op == "Add") v = x + y;
      else if (op == "Sub") v = x - y;
      else if (op == "Mul") v = x * y;
      else if (op == "Div") v = x / y;
      else if (op == "Pow") v = std::pow(x, y);
      else if (op == "Min") v = std::min(x, y);
      else if (op == "Max") v = std::max(x, y);
      else if (op == "Mod") v = std::fmod(x, y);
      else if (op == "Equal") v = x == y;
      else if (op == "Less") v = x < y;
      else if (op == "Greater") v = x > y;
      else err(fmt::format("op {} on float constants", op));
      if (is_float_dtype(r.dtype)) r.f[size_t(k)] = float(v); else r.i[size_t(k)] = v != 0;
      return;
    }
    const int64_t x = a.i[size_t(off[0])], y = b.i[size_t(off[1])];
    int64_t v;
    // Wrapping arithmetic through uint64 keeps overflow defined (shape math never overflows).
    if (op == "Add") v = int64_t(uint64_t(x) + uint64_t(y));
    else if (op == "Sub") v = int64_t(uint64_t(x) - uint64_t(y));
    else if (op == "Mul") v = int64_t(uint64_t(x) * uint64_t(y));
    else if (op == "Div" || op == "Mod") {
      if (y == 0) err(fmt::format("integer {} by zero in a constant expression", op));
      if (x == INT64_MIN && y == -1) err("integer overflow in a constant expression");
      v = op == "Div" ? x / y : x % y;
    } else if (op == "Pow") {
      v = to_i64(std::pow(double(x), double(y)));
    } else if (op == "Min") v = std::min(x, y);
    else if (op == "Max") v = std::max(x, y);
    else if (op == "Equal") v = x == y;
    else if (op == "Less") v = x < y;
    else if (op == "Greater") v = x > y;
    else if (op == "And") v = (x != 0) && (y != 0);
    else if (op == "Or") v = (x != 0) || (y != 0);
    else err(fmt::format("op {} on integer constants", op));
    r.i[size_t(k)] = v;
  });
  return r;
}

Const unary(const std::string& op, const Const& a) {
  Const r = a;
  if (op == "Not") {
    if (is_float_dtype(a.dtype)) err("Not of a float constant");
    for (auto& v : r.i) v = v == 0;
    return r;
  }
  if (!is_float_dtype(a.dtype)) {
    for (auto& v : r.i) {
      if (op == "Neg") v = int64_t(0ull - uint64_t(v));
      else if (op == "Abs") v = v < 0 ? int64_t(0ull - uint64_t(v)) : v;
      else if (op == "Relu") v = std::max<int64_t>(v, 0);
      else if (op == "Floor" || op == "Ceil") {}
      else err(fmt::format("op {} on integer constants", op));
    }
    return r;
  }
  for (auto& v : r.f) {
    const double x = v;
    double y;
    if (op == "Neg") y = -x;
    else if (op == "Abs") y = std::fabs(x);
    else if (op == "Floor") y = std::floor(x);
    else if (op == "Ceil") y = std::ceil(x);
    else if (op == "Sqrt") y = std::sqrt(x);
    else if (op == "Relu") y = std::max(x, 0.0);
    else if (op == "Sigmoid") y = 1.0 / (1.0 + std::exp(-x));
    else if (op == "Erf") y = std::erf(x);
    else if (op == "Exp") y = std::exp(x);
    else if (op == "Log") y = std::log(x);
    else if (op == "Reciprocal") y = 1.0 / x;
    else err(fmt::format("op {} on float constants", op));
    v = float(y);
  }
  return r;
}

Const reshape(const Const& a, Shape s) {
  if (checked_numel(s) != a.size())
    err(fmt::format("cannot reshape {} elements into {}", a.size(), shape_str(s)));
  Const r = a;
  r.shape = std::move(s);
  return r;
}

Shape resolve_reshape(const Shape& in, const std::vector<int64_t>& target, bool allowzero) {
  Shape t = target;
  int64_t infer_at = -1;
  for (size_t k = 0; k < t.size(); ++k) {
    if (t[k] == 0 && !allowzero) {
      if (k >= in.size()) err(fmt::format("shape {} copies dim {} (0) but the input has rank {}", shape_str(target), k, in.size()));
      t[k] = in[k];
    } else if (t[k] == -1) {
      if (infer_at >= 0) err(fmt::format("shape {} has more than one -1", shape_str(target)));
      infer_at = int64_t(k);
    } else if (t[k] < 0) {
      err(fmt::format("shape {} has invalid dim {}", shape_str(target), t[k]));
    }
  }
  const int64_t n = checked_numel(in, int64_t(1) << 62);
  if (infer_at >= 0) {
    Shape known = t;
    known.erase(known.begin() + infer_at);
    const int64_t k = checked_numel(known, int64_t(1) << 62);
    if (k == 0 || n % k) err(fmt::format("cannot reshape {} into {}", shape_str(in), shape_str(target)));
    t[size_t(infer_at)] = n / k;
  }
  if (checked_numel(t, int64_t(1) << 62) != n)
    err(fmt::format("cannot reshape {} ({} elements) into {}", shape_str(in), n, shape_str(target)));
  return t;
}

Const concat(const std::vector<const Const*>& xs, int64_t axis) {
  if (xs.empty()) err("Concat of no inputs");
  const Const& x0 = *xs[0];
  const int64_t ax = norm_axis(axis, int64_t(x0.shape.size()));
  Shape os = x0.shape;
  os[size_t(ax)] = 0;
  for (const Const* x : xs) {
    if (x->shape.size() != x0.shape.size()) err("Concat inputs differ in rank");
    if (is_float_dtype(x->dtype) != is_float_dtype(x0.dtype)) err("Concat inputs differ in dtype");
    for (size_t d = 0; d < os.size(); ++d)
      if (int64_t(d) != ax && x->shape[d] != x0.shape[d]) err("Concat inputs differ outside the axis");
    os[size_t(ax)] += x->shape[size_t(ax)];
  }
  Const r = like(x0, os);
  const int64_t outer = checked_numel(Shape(os.begin(), os.begin() + ax));
  const int64_t inner = checked_numel(Shape(os.begin() + ax + 1, os.end()));
  size_t w = 0;
  for (int64_t o = 0; o < outer; ++o)
    for (const Const* x : xs) {
      const int64_t chunk = x->shape[size_t(ax)] * inner;
      for (int64_t k = 0; k < chunk; ++k) copy_elem(r, w++, *x, size_t(o * chunk + k));
    }
  return r;
}

Const gather(const Const& data, const Const& indices, int64_t axis) {
  if (is_float_dtype(indices.dtype)) err("Gather indices must be integers");
  const int64_t ax = norm_axis(axis, int64_t(data.shape.size()));
  const int64_t len = data.shape[size_t(ax)];
  Shape os(data.shape.begin(), data.shape.begin() + ax);
  os.insert(os.end(), indices.shape.begin(), indices.shape.end());
  os.insert(os.end(), data.shape.begin() + ax + 1, data.shape.end());
  Const r = like(data, os);
  const int64_t outer = checked_numel(Shape(data.shape.begin(), data.shape.begin() + ax));
  const int64_t inner = checked_numel(Shape(data.shape.begin() + ax + 1, data.shape.end()));
  size_t w = 0;
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t idx : indices.i) {
      const int64_t j = idx < 0 ? idx + len : idx;
      if (j < 0 || j >= len) err(fmt::format("Gather index {} is out of range for dim {}", idx, len));
      for (int64_t k = 0; k < inner; ++k) copy_elem(r, w++, data, size_t((o * len + j) * inner + k));
    }
  return r;
}

Const slice(const Const& a, const std::vector<int64_t>& starts, const std::vector<int64_t>& ends,
            const std::vector<int64_t>& axes_in, const std::vector<int64_t>& steps_in) {
  const int64_t rank = int64_t(a.shape.size());
  if (starts.size() != ends.size()) err("Slice starts and ends differ in length");
  std::vector<int64_t> axes = axes_in, steps = steps_in;
  if (axes.empty()) { axes.resize(starts.size()); std::iota(axes.begin(), axes.end(), 0); }
  if (steps.empty()) steps.assign(starts.size(), 1);
  if (axes.size() != starts.size() || steps.size() != starts.size()) err("Slice axes/steps differ in length from starts");
  std::vector<int64_t> b(size_t(rank), 0), st(size_t(rank), 1), cnt(a.shape);
  for (size_t k = 0; k < starts.size(); ++k) {
    const int64_t ax = norm_axis(axes[k], rank);
    const int64_t dim = a.shape[size_t(ax)], s = steps[k];
    if (s == 0) err("Slice step is 0");
    int64_t lo = starts[k] < 0 ? starts[k] + dim : starts[k];
    int64_t hi = ends[k] < 0 ? ends[k] + dim : ends[k];
    if (s > 0) { lo = std::clamp<int64_t>(lo, 0, dim); hi = std::clamp<int64_t>(hi, 0, dim); }
    else { lo = std::clamp<int64_t>(lo, 0, dim - 1); hi = std::clamp<int64_t>(hi, -1, dim - 1); }
    const int64_t c = s > 0 ? (hi > lo ? (hi - lo + s - 1) / s : 0) : (lo > hi ? (lo - hi + (-s) - 1) / (-s) : 0);
    b[size_t(ax)] = lo; st[size_t(ax)] = s; cnt[size_t(ax)] = c;
  }
  Const r = like(a, cnt);
  const auto in_st = strides_of(a.shape);
  std::vector<int64_t> step_st(static_cast<size_t>(rank));
  int64_t base = 0;
  for (size_t d = 0; d < size_t(rank); ++d) { step_st[d] = in_st[d] * st[d]; base += b[d] * in_st[d]; }
  for_each_elem(cnt, {step_st}, [&](int64_t k, const std::vector<int64_t>& off) { copy_elem(r, size_t(k), a, size_t(base + off[0])); });
  return r;
}

Const transpose(const Const& a, std::vector<int64_t> perm) {
  const size_t rank = a.shape.size();
  if (perm.empty()) { perm.resize(rank); std::iota(perm.rbegin(), perm.rend(), 0); }
  if (perm.size() != rank) err("Transpose perm length differs from rank");
  std::vector<bool> seen(rank, false);
  Shape os(rank);
  const auto in_st = strides_of(a.shape);
  std::vector<int64_t> st(rank);
  for (size_t d = 0; d < rank; ++d) {
    const int64_t p = norm_axis(perm[d], int64_t(rank));
    if (seen[size_t(p)]) err("Transpose perm repeats an axis");
    seen[size_t(p)] = true;
    os[d] = a.shape[size_t(p)];
    st[d] = in_st[size_t(p)];
  }
  Const r = like(a, os);
  for_each_elem(os, {st}, [&](int64_t k, const std::vector<int64_t>& off) { copy_elem(r, size_t(k), a, size_t(off[0])); });
  return r;
}

Const where(const Const& c, const Const& a, const Const& b) {
  if (is_float_dtype(a.dtype) != is_float_dtype(b.dtype)) err("Where branches differ in dtype");
  const Shape os = bshape(bshape(c.shape, a.shape), b.shape);
  Const r = like(a, os);
  for_each_elem(os, {bstrides(c.shape, os), bstrides(a.shape, os), bstrides(b.shape, os)},
           [&](int64_t k, const std::vector<int64_t>& off) {
             if (c.at(size_t(off[0])) != 0) copy_elem(r, size_t(k), a, size_t(off[1]));
             else copy_elem(r, size_t(k), b, size_t(off[2]));
           });
  return r;
}

Const expand(const Const& a, const Shape& s) {
  const Shape os = bshape(a.shape, s);
  Const r = like(a, os);
  for_each_elem(os, {bstrides(a.shape, os)}, [&](int64_t k, const std::vector<int64_t>& off) { copy_elem(r, size_t(k), a, size_t(off[0])); });
  return r;
}

}  // namespace vilrt::onnx::detail
