// Naive reference kernels. Loop order favours readability; sums are accumulated in double.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::ref {

using ir::Node;
using ir::OpType;
using Inputs = std::vector<const Tensor*>;

// NaN in, NaN out (IEEE / PyTorch): every activation below passes NaN through.
float relu(float x) { return std::isnan(x) ? x : (x > 0.f ? x : 0.f); }
float hardsigmoid(float x, float alpha, float beta) {
  const float v = alpha * x + beta;
  return std::isnan(v) ? v : std::clamp(v, 0.f, 1.f);
}
float hardswish(float x) { return x * hardsigmoid(x); }
float sigmoid(float x) { return float(1.0 / (1.0 + std::exp(-double(x)))); }
float gelu(float x) { return float(0.5 * double(x) * (1.0 + std::erf(double(x) / std::sqrt(2.0)))); }
float gelu_tanh(float x) {
  const double d = x;
  return float(0.5 * d * (1.0 + std::tanh(std::sqrt(2.0 / M_PI) * (d + 0.044715 * d * d * d))));
}
float silu(float x) { return float(double(x) / (1.0 + std::exp(-double(x)))); }
float activate(ir::Activation a, float x, float alpha, float beta) {
  using A = ir::Activation;
  switch (a) {
    case A::None: return x;
    case A::Relu: return relu(x);
    case A::HardSwish: return hardswish(x);
    case A::HardSigmoid: return hardsigmoid(x, alpha, beta);
    case A::Sigmoid: return sigmoid(x);
    case A::Gelu: return gelu(x);
    case A::GeluTanh: return gelu_tanh(x);
    case A::SiLU: return silu(x);
  }
  throw Error(ErrorCategory::Unsupported, fmt::format("activation #{} has no reference implementation", unsigned(a)));
}

namespace {

[[noreturn]] void unsupported(const Node& n, const std::string& what) {
  throw Error(ErrorCategory::Unsupported, fmt::format("node '{}' ({}): {}", n.name, ir::op_name(n.op), what));
}

std::vector<int64_t> strides_of(const Shape& s) {
  std::vector<int64_t> st(s.size(), 1);
  for (int64_t i = int64_t(s.size()) - 2; i >= 0; --i) st[size_t(i)] = st[size_t(i + 1)] * s[size_t(i + 1)];
  return st;
}

// Strides of `in` broadcast against output shape `out` (0 on broadcast dims).
std::vector<int64_t> broadcast_strides(const Shape& in, const Shape& out) {
  std::vector<int64_t> st(out.size(), 0);
  const auto s = strides_of(in);
  const size_t off = out.size() - in.size();
  for (size_t i = 0; i < in.size(); ++i) st[i + off] = in[i] == 1 ? 0 : s[i];
  return st;
}

// Calls f(out_index, in_offsets...) over every element of `out`.
template <typename F>
void for_each_index(const Shape& out, F f) {
  const int64_t n = numel(out);
  std::vector<int64_t> idx(out.size(), 0);
  for (int64_t flat = 0; flat < n; ++flat) {
    f(flat, idx);
    for (int64_t d = int64_t(out.size()) - 1; d >= 0; --d) {
      if (++idx[size_t(d)] < out[size_t(d)]) break;
      idx[size_t(d)] = 0;
    }
  }
}

int64_t dot(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  int64_t r = 0;
  for (size_t i = 0; i < a.size(); ++i) r += a[i] * b[i];
  return r;
}

Shape out_shape(const Node& n, const Inputs& in) {
  std::vector<std::optional<Shape>> s;
  for (const Tensor* t : in) s.emplace_back(t ? std::optional<Shape>(t->shape) : std::nullopt);
  return ir::op_schema(n.op).infer(n, s).at(0);
}

std::vector<Tensor> conv(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const Tensor& w = *in[1];
  const Tensor* b = in.size() > 2 ? in[2] : nullptr;
  const Shape os = out_shape(n, in);
  const bool one_d = x.rank() == 3;
  const int64_t sp = one_d ? 1 : 2;
  const auto st = n.attr_ints("strides", std::vector<int64_t>(size_t(sp), 1));
  const auto dl = n.attr_ints("dilations", std::vector<int64_t>(size_t(sp), 1));
  const auto pd = n.attr_ints("pads", std::vector<int64_t>(size_t(2 * sp), 0));
  // View 1-D as 2-D with H = 1.
  const int64_t N = x.dim(0), C = x.dim(1), H = one_d ? 1 : x.dim(2), W = x.dim(-1);
  const int64_t M = w.dim(0), Cg = w.dim(1), KH = one_d ? 1 : w.dim(2), KW = w.dim(-1);
  const int64_t OH = one_d ? 1 : os[2], OW = os.back();
  const int64_t sh = one_d ? 1 : st[0], sw = st.back(), dh = one_d ? 1 : dl[0], dw = dl.back();
  const int64_t ph = one_d ? 0 : pd[0], pw = one_d ? pd[0] : pd[1];
  const int64_t group = n.attr_int("group", 1), Mg = M / group;
  Tensor y(os);
  for (int64_t bn = 0; bn < N; ++bn)
    for (int64_t m = 0; m < M; ++m) {
      const int64_t g = m / Mg;
      for (int64_t oh = 0; oh < OH; ++oh)
        for (int64_t ow = 0; ow < OW; ++ow) {
          double acc = b ? b->data[size_t(m)] : 0.0;
          for (int64_t c = 0; c < Cg; ++c) {
            const int64_t ic = g * Cg + c;
            for (int64_t kh = 0; kh < KH; ++kh) {
              const int64_t ih = oh * sh - ph + kh * dh;
              if (ih < 0 || ih >= H) continue;
              for (int64_t kw = 0; kw < KW; ++kw) {
                const int64_t iw = ow * sw - pw + kw * dw;
                if (iw < 0 || iw >= W) continue;
                acc += double(x.data[size_t(((bn * C + ic) * H + ih) * W + iw)]) *
                       double(w.data[size_t(((m * Cg + c) * KH + kh) * KW + kw)]);
              }
            }
          }
          y.data[size_t(((bn * M + m) * OH + oh) * OW + ow)] = float(acc);
        }
    }
  return {std::move(y)};
}

std::vector<Tensor> batch_norm(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const float eps = ir::attr_float(n, "epsilon");
  Tensor y(x.shape);
  const int64_t N = x.dim(0), C = x.dim(1), inner = x.size() / (N * C);
  for (int64_t b = 0; b < N; ++b)
    for (int64_t c = 0; c < C; ++c) {
      const double inv = 1.0 / std::sqrt(double(in[4]->data[size_t(c)]) + eps);
      for (int64_t i = 0; i < inner; ++i) {
        const size_t k = size_t((b * C + c) * inner + i);
        y.data[k] = float((double(x.data[k]) - in[3]->data[size_t(c)]) * inv * in[1]->data[size_t(c)] + in[2]->data[size_t(c)]);
      }
    }
  return {std::move(y)};
}

std::vector<Tensor> unary(const Node& n, const Inputs& in) {
  Tensor y = *in[0];
  if (n.op == OpType::Erf) {
    for (float& v : y.data) v = std::erf(v);
  } else if (n.op == OpType::Sqrt) {
    for (float& v : y.data) v = std::sqrt(v);
  } else if (const auto act = ir::activation_of(n)) {
    const bool ab = *act == ir::Activation::HardSigmoid;
    const float alpha = ab ? ir::attr_float(n, "alpha") : 0.f, beta = ab ? ir::attr_float(n, "beta") : 0.f;
    for (float& v : y.data) v = activate(*act, v, alpha, beta);
  } else if (n.op == OpType::Gelu) {
    unsupported(n, fmt::format("attribute 'approximate' = '{}'", ir::attr_string(n, "approximate")));
  } else {
    unsupported(n, "not a unary op");
  }
  return {std::move(y)};
}

std::vector<Tensor> binary(const Node& n, const Inputs& in) {
  const Tensor& a = *in[0];
  const Tensor& b = *in[1];
  const Shape os = ir::broadcast_shapes(a.shape, b.shape);
  const auto sa = broadcast_strides(a.shape, os), sb = broadcast_strides(b.shape, os);
  Tensor y(os);
  for_each_index(os, [&](int64_t flat, const std::vector<int64_t>& idx) {
    const double x = a.data[size_t(dot(idx, sa))], z = b.data[size_t(dot(idx, sb))];
    double r = 0;
    switch (n.op) {
      case OpType::Add: r = x + z; break;
      case OpType::Sub: r = x - z; break;
      case OpType::Mul: r = x * z; break;
      case OpType::Div: r = x / z; break;
      case OpType::Pow: r = std::pow(x, z); break;
      default: unsupported(n, "not a binary op");
    }
    y.data[size_t(flat)] = float(r);
  });
  return {std::move(y)};
}

// Mean over a set of axes (reduced dims kept as size 1 in `keep_shape`).
Tensor mean_over(const Tensor& x, const std::vector<bool>& red) {
  Shape ks = x.shape;
  int64_t count = 1;
  for (size_t i = 0; i < ks.size(); ++i)
    if (red[i]) { count *= ks[i]; ks[i] = 1; }
  std::vector<double> acc(size_t(numel(ks)), 0.0);
  const auto so = strides_of(ks);
  for_each_index(x.shape, [&](int64_t flat, const std::vector<int64_t>& idx) {
    int64_t o = 0;
    for (size_t i = 0; i < idx.size(); ++i) o += red[i] ? 0 : idx[i] * so[i];
    acc[size_t(o)] += x.data[size_t(flat)];
  });
  Tensor y(ks);
  for (size_t i = 0; i < acc.size(); ++i) y.data[i] = float(acc[i] / double(count));
  return y;
}

std::vector<Tensor> gap(const Node&, const Inputs& in) {
  std::vector<bool> red(size_t(in[0]->rank()), false);
  for (size_t i = 2; i < red.size(); ++i) red[i] = true;
  return {mean_over(*in[0], red)};
}

std::vector<Tensor> reduce_mean(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  std::vector<int64_t> axes = n.attr_ints("axes");
  if (axes.empty()) { axes.resize(size_t(x.rank())); std::iota(axes.begin(), axes.end(), 0); }
  std::vector<bool> red(size_t(x.rank()), false);
  for (int64_t a : axes) red[size_t(a < 0 ? a + x.rank() : a)] = true;
  Tensor y = mean_over(x, red);
  y.shape = out_shape(n, in);
  return {std::move(y)};
}

std::vector<Tensor> matmul(const Node& n, const Inputs& in) {
  Tensor a = *in[0], b = *in[1];
  const Shape os = out_shape(n, in);
  if (a.rank() == 1) a.shape.insert(a.shape.begin(), 1);
  if (b.rank() == 1) b.shape.push_back(1);
  const int64_t M = a.dim(-2), K = a.dim(-1), N = b.dim(-1);
  const Shape ba(a.shape.begin(), a.shape.end() - 2), bb(b.shape.begin(), b.shape.end() - 2);
  const Shape bo = ir::broadcast_shapes(ba, bb);
  const auto sa = broadcast_strides(ba, bo), sb = broadcast_strides(bb, bo);
  Tensor y(os);
  for_each_index(bo, [&](int64_t flat, const std::vector<int64_t>& idx) {
    const float* pa = a.ptr() + dot(idx, sa) * M * K;
    const float* pb = b.ptr() + dot(idx, sb) * K * N;
    float* py = y.ptr() + flat * M * N;
    for (int64_t i = 0; i < M; ++i)
      for (int64_t j = 0; j < N; ++j) {
        double acc = 0;
        for (int64_t k = 0; k < K; ++k) acc += double(pa[i * K + k]) * double(pb[k * N + j]);
        py[i * N + j] = float(acc);
      }
  });
  return {std::move(y)};
}

std::vector<Tensor> gemm(const Node& n, const Inputs& in) {
  const Tensor& a = *in[0];
  const Tensor& b = *in[1];
  const Tensor* c = in.size() > 2 ? in[2] : nullptr;
  const bool ta = n.attr_int("transA", 0), tb = n.attr_int("transB", 0);
  const double alpha = n.attr_float("alpha", 1.f), beta = n.attr_float("beta", 1.f);
  const Shape os = out_shape(n, in);
  const int64_t M = os[0], N = os[1], K = ta ? a.dim(0) : a.dim(1);
  Tensor y(os);
  std::vector<int64_t> sc;
  if (c) sc = broadcast_strides(c->shape, os);
  for (int64_t i = 0; i < M; ++i)
    for (int64_t j = 0; j < N; ++j) {
      double acc = 0;
      for (int64_t k = 0; k < K; ++k)
        acc += double(ta ? a.data[size_t(k * M + i)] : a.data[size_t(i * K + k)]) *
               double(tb ? b.data[size_t(j * K + k)] : b.data[size_t(k * N + j)]);
      double r = alpha * acc;
      if (c) r += beta * double(c->data[size_t(i * sc[0] + j * sc[1])]);
      y.data[size_t(i * N + j)] = float(r);
    }
  return {std::move(y)};
}

// Splits x into (outer, axis-extent, inner) around `axis`.
void split_axis(const Shape& s, int64_t axis, int64_t& outer, int64_t& len, int64_t& inner) {
  outer = numel(Shape(s.begin(), s.begin() + axis));
  len = s[size_t(axis)];
  inner = numel(Shape(s.begin() + axis + 1, s.end()));
}

std::vector<Tensor> softmax(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  int64_t axis = n.attr_int("axis", -1);
  if (axis < 0) axis += x.rank();
  int64_t outer, len, inner;
  split_axis(x.shape, axis, outer, len, inner);
  Tensor y(x.shape);
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t i = 0; i < inner; ++i) {
      const auto at = [&](int64_t k) { return size_t((o * len + k) * inner + i); };
      double mx = -INFINITY, sum = 0;
      for (int64_t k = 0; k < len; ++k) mx = std::max(mx, double(x.data[at(k)]));
      for (int64_t k = 0; k < len; ++k) sum += std::exp(double(x.data[at(k)]) - mx);
      for (int64_t k = 0; k < len; ++k) y.data[at(k)] = float(std::exp(double(x.data[at(k)]) - mx) / sum);
    }
  return {std::move(y)};
}

std::vector<Tensor> layer_norm(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  int64_t axis = n.attr_int("axis", -1);
  if (axis < 0) axis += x.rank();
  const double eps = n.attr_float("epsilon", 1e-5f);
  const int64_t outer = numel(Shape(x.shape.begin(), x.shape.begin() + axis)), len = x.size() / std::max<int64_t>(outer, 1);
  const Tensor* scale = in.size() > 1 ? in[1] : nullptr;
  const Tensor* bias = in.size() > 2 ? in[2] : nullptr;
  Tensor y(x.shape);
  for (int64_t o = 0; o < outer; ++o) {
    const float* p = x.ptr() + o * len;
    double mean = 0, var = 0;
    for (int64_t k = 0; k < len; ++k) mean += p[k];
    mean /= double(len);
    for (int64_t k = 0; k < len; ++k) var += (p[k] - mean) * (p[k] - mean);
    var /= double(len);
    const double inv = 1.0 / std::sqrt(var + eps);
    for (int64_t k = 0; k < len; ++k) {
      double v = (p[k] - mean) * inv;
      if (scale) v *= scale->data[size_t(k)];
      if (bias) v += bias->data[size_t(k)];
      y.data[size_t(o * len + k)] = float(v);
    }
  }
  return {std::move(y)};
}

std::vector<Tensor> concat(const Node& n, const Inputs& in) {
  const Shape os = out_shape(n, in);
  int64_t axis = n.attr_int("axis", 0);
  if (axis < 0) axis += int64_t(os.size());
  Tensor y(os);
  int64_t outer, len, inner;
  split_axis(os, axis, outer, len, inner);
  int64_t off = 0;
  for (const Tensor* t : in) {
    const int64_t l = t->shape[size_t(axis)];
    for (int64_t o = 0; o < outer; ++o)
      std::copy_n(t->ptr() + o * l * inner, l * inner, y.ptr() + (o * len + off) * inner);
    off += l;
  }
  return {std::move(y)};
}

std::vector<Tensor> reshape_like(const Node& n, const Inputs& in) {
  Tensor y = *in[0];
  y.shape = out_shape(n, in);
  return {std::move(y)};
}

std::vector<Tensor> transpose(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  std::vector<int64_t> perm = n.attr_ints("perm");
  if (perm.empty()) { perm.resize(size_t(x.rank())); std::iota(perm.rbegin(), perm.rend(), 0); }
  const Shape os = out_shape(n, in);
  const auto sx = strides_of(x.shape);
  std::vector<int64_t> s(os.size());
  for (size_t i = 0; i < os.size(); ++i) s[i] = sx[size_t(perm[i] < 0 ? perm[i] + x.rank() : perm[i])];
  Tensor y(os);
  for_each_index(os, [&](int64_t flat, const std::vector<int64_t>& idx) { y.data[size_t(flat)] = x.data[size_t(dot(idx, s))]; });
  return {std::move(y)};
}

std::vector<Tensor> slice(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const auto dims = ir::slice_dims(n, x.shape);
  const Shape os = out_shape(n, in);
  const auto sx = strides_of(x.shape);
  Tensor y(os);
  for_each_index(os, [&](int64_t flat, const std::vector<int64_t>& idx) {
    int64_t o = 0;
    for (size_t i = 0; i < idx.size(); ++i) o += (dims[i].start + idx[i] * dims[i].step) * sx[i];
    y.data[size_t(flat)] = x.data[size_t(o)];
  });
  return {std::move(y)};
}

// ONNX Resize coordinate transform: output coordinate -> input coordinate.
double source_coord(const std::string& mode, int64_t out_i, int64_t in_len, int64_t out_len, double scale) {
  if (mode == "align_corners") return out_len == 1 ? 0.0 : double(out_i) * double(in_len - 1) / double(out_len - 1);
  if (mode == "asymmetric") return double(out_i) / scale;
  if (mode == "pytorch_half_pixel" && out_len == 1) return 0.0;
  return (double(out_i) + 0.5) / scale - 0.5;  // half_pixel, pytorch_half_pixel
}

int64_t nearest_index(const std::string& nm, double x, int64_t in_len) {
  int64_t i;
  if (nm == "floor") i = int64_t(std::floor(x));
  else if (nm == "ceil") i = int64_t(std::ceil(x));
  else if (nm == "round_prefer_ceil") i = int64_t(std::floor(x + 0.5));
  else i = int64_t(std::ceil(x - 0.5));  // round_prefer_floor (ONNX default)
  return std::clamp<int64_t>(i, 0, in_len - 1);
}

std::vector<Tensor> resize(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const Shape os = out_shape(n, in);
  const std::string mode = n.attr_string("mode", "linear");
  const std::string ct = n.attr_string("coordinate_transformation_mode", "half_pixel");
  const std::string nm = n.attr_string("nearest_mode", "round_prefer_floor");
  if (nm != "round_prefer_floor" && nm != "round_prefer_ceil" && nm != "floor" && nm != "ceil")
    unsupported(n, fmt::format("attribute 'nearest_mode' = '{}'", nm));
  const auto sc = n.attr_floats("scales");
  const int64_t N = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3), OH = os[2], OW = os[3];
  const double sh = sc.size() == 4 ? sc[2] : double(OH) / double(H), sw = sc.size() == 4 ? sc[3] : double(OW) / double(W);
  Tensor y(os);
  for (int64_t p = 0; p < N * C; ++p) {
    const float* src = x.ptr() + p * H * W;
    float* dst = y.ptr() + p * OH * OW;
    for (int64_t oy = 0; oy < OH; ++oy) {
      const double fy = source_coord(ct, oy, H, OH, sh);
      for (int64_t ox = 0; ox < OW; ++ox) {
        const double fx = source_coord(ct, ox, W, OW, sw);
        if (mode == "nearest") {
          dst[oy * OW + ox] = src[nearest_index(nm, fy, H) * W + nearest_index(nm, fx, W)];
          continue;
        }
        const double cy = std::clamp(fy, 0.0, double(H - 1)), cx = std::clamp(fx, 0.0, double(W - 1));
        const int64_t y0 = int64_t(std::floor(cy)), x0 = int64_t(std::floor(cx));
        const int64_t y1 = std::min(y0 + 1, H - 1), x1 = std::min(x0 + 1, W - 1);
        const double ly = cy - double(y0), lx = cx - double(x0);
        dst[oy * OW + ox] = float((1 - ly) * ((1 - lx) * src[y0 * W + x0] + lx * src[y0 * W + x1]) +
                                  ly * ((1 - lx) * src[y1 * W + x0] + lx * src[y1 * W + x1]));
      }
    }
  }
  return {std::move(y)};
}


// ---- compiler-internal ops (created by compiler passes; docs/passes.md) ----

std::vector<Tensor> fused_conv(const Node& n, const Inputs& in) {
  Inputs conv_in{in[0], in[1], in.size() > 2 ? in[2] : nullptr};
  Tensor y = std::move(conv(n, conv_in)[0]);
  const ir::Activation act = ir::activation_attr(n.op, n.attrs, "activation");
  const float alpha = ir::attr_float(n, "alpha"), beta = ir::attr_float(n, "beta");
  const Tensor* r = in.size() > 3 ? in[3] : nullptr;
  const Tensor* ga = in.size() > 4 ? in[4] : nullptr;
  const Tensor* gb = in.size() > 5 ? in[5] : nullptr;
  for (size_t i = 0; i < y.data.size(); ++i) {
    float v = activate(act, y.data[i], alpha, beta);
    if (ga && gb) v = float(double(v) * ga->data[i] + (1.0 - double(v)) * gb->data[i]);
    if (r) v = float(double(v) + r->data[i]);
    y.data[i] = v;
  }
  return {std::move(y)};
}

std::vector<Tensor> squeeze_excite(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const int64_t B = x.dim(0), C = x.dim(1), HW = x.dim(2) * x.dim(3), S = in[1]->dim(0);
  const ir::Activation act = ir::activation_attr(n.op, n.attrs, "activation"), gate = ir::activation_attr(n.op, n.attrs, "gate");
  const float alpha = ir::attr_float(n, "alpha"), beta = ir::attr_float(n, "beta");
  Tensor y(x.shape);
  std::vector<float> pooled(static_cast<size_t>(C)), hidden(static_cast<size_t>(S));
  for (int64_t b = 0; b < B; ++b) {
    const float* xb = x.ptr() + b * C * HW;
    for (int64_t c = 0; c < C; ++c) {
      double acc = 0;
      for (int64_t i = 0; i < HW; ++i) acc += xb[c * HW + i];
      pooled[size_t(c)] = float(acc / double(HW));
    }
    for (int64_t j = 0; j < S; ++j) {
      double acc = in[2]->data[size_t(j)];
      for (int64_t c = 0; c < C; ++c) acc += double(in[1]->data[size_t(j * C + c)]) * pooled[size_t(c)];
      hidden[size_t(j)] = activate(act, float(acc), alpha, beta);
    }
    for (int64_t c = 0; c < C; ++c) {
      double acc = in[4]->data[size_t(c)];
      for (int64_t j = 0; j < S; ++j) acc += double(in[3]->data[size_t(c * S + j)]) * hidden[size_t(j)];
      const float sc = activate(gate, float(acc), alpha, beta);
      for (int64_t i = 0; i < HW; ++i) y.data[size_t((b * C + c) * HW + i)] = sc * xb[c * HW + i];
    }
  }
  return {std::move(y)};
}

std::vector<Tensor> eca(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const Tensor& w = *in[1];
  const int64_t B = x.dim(0), C = x.dim(1), HW = x.dim(2) * x.dim(3), K = w.dim(2);
  const int64_t pad = ir::eca_pad(n.attrs, K);
  Tensor y(x.shape);
  std::vector<float> pooled(static_cast<size_t>(C));
  for (int64_t b = 0; b < B; ++b) {
    const float* xb = x.ptr() + b * C * HW;
    for (int64_t c = 0; c < C; ++c) {
      double acc = 0;
      for (int64_t i = 0; i < HW; ++i) acc += xb[c * HW + i];
      pooled[size_t(c)] = float(acc / double(HW));
    }
    for (int64_t c = 0; c < C; ++c) {
      double acc = 0;
      for (int64_t k = 0; k < K; ++k) {
        const int64_t ic = c - pad + k;
        if (ic >= 0 && ic < C) acc += double(w.data[size_t(k)]) * pooled[size_t(ic)];
      }
      const float sc = sigmoid(float(acc));
      for (int64_t i = 0; i < HW; ++i) y.data[size_t((b * C + c) * HW + i)] = xb[c * HW + i] * sc;
    }
  }
  return {std::move(y)};
}

std::vector<Tensor> coord_attention(const Node& n, const Inputs& in) {
  const Tensor& x = *in[0];
  const int64_t B = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3), M = in[1]->dim(0), P = H + W;
  const ir::Activation act = ir::activation_attr(n.op, n.attrs, "activation");
  // CoordAttention has no alpha / beta: a HardSigmoid hidden activation takes the op's defaults.
  const float alpha = ir::attr_float(OpType::HardSigmoid, {}, "alpha"), beta = ir::attr_float(OpType::HardSigmoid, {}, "beta");
  const float* w1 = in[1]->ptr();
  const float* b1 = in[2]->ptr();
  const float* wh = in[3]->ptr();
  const float* bh = in[4]->ptr();
  const float* ww = in[5]->ptr();
  const float* bw = in[6]->ptr();
  Tensor y(x.shape);
  std::vector<float> pooled(static_cast<size_t>(C * P)), hid(static_cast<size_t>(M * P)), ah(static_cast<size_t>(C * H)),
      aw(static_cast<size_t>(C * W));
  for (int64_t b = 0; b < B; ++b) {
    const float* xb = x.ptr() + b * C * H * W;
    for (int64_t c = 0; c < C; ++c) {
      for (int64_t h = 0; h < H; ++h) {  // mean over W
        double acc = 0;
        for (int64_t w = 0; w < W; ++w) acc += xb[(c * H + h) * W + w];
        pooled[size_t(c * P + h)] = float(acc / double(W));
      }
      for (int64_t w = 0; w < W; ++w) {  // mean over H
        double acc = 0;
        for (int64_t h = 0; h < H; ++h) acc += xb[(c * H + h) * W + w];
        pooled[size_t(c * P + H + w)] = float(acc / double(H));
      }
    }
    for (int64_t m = 0; m < M; ++m)
      for (int64_t p = 0; p < P; ++p) {
        double acc = b1[m];
        for (int64_t c = 0; c < C; ++c) acc += double(w1[m * C + c]) * pooled[size_t(c * P + p)];
        hid[size_t(m * P + p)] = activate(act, float(acc), alpha, beta);
      }
    for (int64_t c = 0; c < C; ++c) {
      for (int64_t h = 0; h < H; ++h) {
        double acc = bh[c];
        for (int64_t m = 0; m < M; ++m) acc += double(wh[c * M + m]) * hid[size_t(m * P + h)];
        ah[size_t(c * H + h)] = sigmoid(float(acc));
      }
      for (int64_t w = 0; w < W; ++w) {
        double acc = bw[c];
        for (int64_t m = 0; m < M; ++m) acc += double(ww[c * M + m]) * hid[size_t(m * P + H + w)];
        aw[size_t(c * W + w)] = sigmoid(float(acc));
      }
    }
    for (int64_t c = 0; c < C; ++c)
      for (int64_t h = 0; h < H; ++h)
        for (int64_t w = 0; w < W; ++w) {
          const size_t k = size_t((c * H + h) * W + w);
          y.data[size_t(b * C * H * W) + k] = float(double(float(double(xb[k]) * aw[size_t(c * W + w)])) * ah[size_t(c * H + h)]);
        }
  }
  return {std::move(y)};
}

std::vector<Tensor> global_query_attention(const Node& n, const Inputs& in) {
  const Tensor& q = *in[0];
  const Tensor& k = *in[1];
  const Tensor& v = *in[2];
  const int64_t B = k.dim(0), D = k.dim(1), N = k.size() / (B * D);
  const double scale = n.attr_float("scale", 1.f);
  Tensor y({B, D, 1});
  std::vector<double> score(static_cast<size_t>(N));  // O(N): one query, one score per position
  for (int64_t b = 0; b < B; ++b) {
    const float* qb = q.ptr() + b * D;
    const float* kb = k.ptr() + b * D * N;
    const float* vb = v.ptr() + b * D * N;
    double mx = -INFINITY;
    for (int64_t p = 0; p < N; ++p) {
      double acc = 0;
      for (int64_t c = 0; c < D; ++c) acc += double(qb[c]) * double(kb[c * N + p]);
      score[size_t(p)] = scale * acc;
      mx = std::max(mx, score[size_t(p)]);
    }
    double sum = 0;
    for (int64_t p = 0; p < N; ++p) sum += (score[size_t(p)] = std::exp(score[size_t(p)] - mx));
    for (int64_t c = 0; c < D; ++c) {
      double acc = 0;
      for (int64_t p = 0; p < N; ++p) acc += double(vb[c * N + p]) * (score[size_t(p)] / sum);
      y.data[size_t(b * D + c)] = float(acc);
    }
  }
  return {std::move(y)};
}

std::vector<Tensor> gate_blend(const Node&, const Inputs& in) {
  const Shape os = ir::broadcast_shapes(ir::broadcast_shapes(in[0]->shape, in[1]->shape), in[2]->shape);
  const auto ss = broadcast_strides(in[0]->shape, os), sa = broadcast_strides(in[1]->shape, os),
             sb = broadcast_strides(in[2]->shape, os);
  Tensor y(os);
  for_each_index(os, [&](int64_t flat, const std::vector<int64_t>& idx) {
    const double g = in[0]->data[size_t(dot(idx, ss))];
    y.data[size_t(flat)] = float(g * in[1]->data[size_t(dot(idx, sa))] + (1.0 - g) * in[2]->data[size_t(dot(idx, sb))]);
  });
  return {std::move(y)};
}

std::vector<Tensor> identity(const Node&, const Inputs& in) { return {*in[0]}; }

using KernelFn = std::vector<Tensor> (*)(const Node&, const Inputs&);

// The reference kernel table, indexed by OpType (checked for completeness at first use).
struct KernelRow { OpType op; KernelFn fn; };
constexpr KernelRow kKernels[] = {  // the ref column of the op table
#define VILRT_OP(Id, min_in, max_in, outs, flags, onnx, infer, macs, ref) {OpType::Id, ref},
#include "vilrt/ir/ops.def"
};
static_assert(std::size(kKernels) == size_t(OpType::kCount), "one reference kernel per op");

KernelFn kernel_for(OpType op) {
  for (const auto& r : kKernels)
    if (r.op == op) return r.fn;
  return nullptr;
}

}  // namespace

bool has_kernel(OpType op) { return kernel_for(op) != nullptr; }

std::vector<Tensor> run_node(const Node& n, const Inputs& inputs) {
  KernelFn fn = kernel_for(n.op);
  if (!fn) throw Error(ErrorCategory::Unsupported, fmt::format("node '{}': op {} has no reference kernel", n.name, ir::op_name(n.op)));
  const auto& s = ir::op_schema(n.op);
  if (int(inputs.size()) < s.min_inputs || int(inputs.size()) > s.max_inputs)
    fail(ErrorCategory::InvalidModel, "node '{}' ({}): given {} inputs", n.name, s.name, inputs.size());
  for (int i = 0; i < s.min_inputs; ++i)
    if (!inputs[size_t(i)]) fail(ErrorCategory::InvalidModel, "node '{}' ({}): input {} is required", n.name, s.name, i);
  return fn(n, inputs);
}

}  // namespace vilrt::ref
