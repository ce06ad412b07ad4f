// Reductions and normalisations: BatchNorm (per-channel affine), GlobalAveragePool, ReduceMean,
// Softmax and LayerNorm over rows.
#include "factories.h"

#include <algorithm>
#include <cmath>

namespace vilrt::cpu {
namespace {

class BatchNormOp final : public Op {
 public:
  PlaneRef x, y;
  std::vector<float> s, b;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->channel_affine(x.at(e), y.at(e), x.n, x.c, x.h * x.w, s.data(), b.data(), e.ex); }
  uint64_t weight_bytes() const override { return (s.size() + b.size()) * 4; }
  const char* impl() const override { return "channel_affine"; }
};

class PoolOp final : public Op {
 public:
  PlaneRef x, y;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->global_avg_pool(x.at(e), y.at(e), x.n, x.c, x.h * x.w, e.ex); }
  const char* impl() const override { return "global_avg_pool"; }
};

class ReduceOp final : public Op {
 public:
  StridedRef x, y;
  int64_t outer = 1, mid = 1, inner = 1;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->reduce_mean3(x.at(e), y.at(e), outer, mid, inner, e.ex); }
  const char* impl() const override { return "reduce_mean3"; }
};

class RowsOp final : public Op {
 public:
  bool softmax = true;
  StridedRef x, y;
  int64_t rows = 1, len = 1;
  float eps = 1e-5f;
  std::vector<float> scale, bias;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    if (softmax) t->softmax_rows(x.at(e), y.at(e), rows, len, e.ex);
    else t->layer_norm_rows(x.at(e), y.at(e), rows, len, eps, scale.empty() ? nullptr : scale.data(), bias.empty() ? nullptr : bias.data(), e.ex);
  }
  const char* impl() const override { return softmax ? "softmax_rows" : "layer_norm_rows"; }
};

// Softmax over an axis with inner extent > 1 ([outer, len, inner], dense): the rows gathered into
// contiguous scratch (a strided copy), softmax_rows there in place, scattered back.
class SoftmaxAxisOp final : public Op {
 public:
  StridedRef x, y;
  int64_t outer = 1, len = 1, inner = 1;
  const KernelTable* t = nullptr;
  int64_t scratch_floats(int) const override { return outer * len * inner; }
  void run(const RunEnv& e) const override {
    Strided s;  // [outer, inner, len], dense, FP32: thread 0's scratch (copy and softmax_rows use none)
    s.p = e.ex.scratch[0];
    const int64_t dims[kMaxRank] = {1, 1, 1, outer, inner, len};
    s.st[3] = inner * len, s.st[4] = len, s.st[5] = 1;
    t->copy(x.at(e), s, dims, e.ex);
    Strided rows = s;
    rows.st[0] = len;
    t->softmax_rows(rows, rows, outer * inner, len, e.ex);
    t->copy(s, y.at(e), dims, e.ex);
  }
  const char* impl() const override { return "softmax_axis"; }
};

}  // namespace

std::unique_ptr<Op> make_batchnorm(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<BatchNormOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  const float eps = node_of(kn).attr_float("epsilon", 1e-5f);
  const auto g = weight_of(p, kn, 1), be = weight_of(p, kn, 2), mu = weight_of(p, kn, 3), var = weight_of(p, kn, 4);
  for (size_t c = 0; c < g.size(); ++c) {
    const double inv = 1.0 / std::sqrt(double(var[c]) + eps);
    op->s.push_back(float(inv * g[c]));
    op->b.push_back(float(be[c] - mu[c] * inv * g[c]));
  }
  return op;
}

std::unique_ptr<Op> make_pool(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<PoolOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  if (p.bindings[kn.operands[0].index].shape.size() < 3) no_fast("pool rank");
  return op;
}

std::unique_ptr<Op> make_reduce_mean(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const Binding& xb = bind_of(p, kn, 0);
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (!xb.is_dense() || !yb.is_dense() || xb.layout != Layout::Plain || yb.layout != Layout::Plain) no_fast("non-dense reduce");
  const ir::Node n = node_of(kn);
  const int64_t r = int64_t(xb.shape.size());
  std::vector<int64_t> axes = n.attr_ints("axes");
  if (axes.empty())
    for (int64_t i = 0; i < r; ++i) axes.push_back(i);
  for (auto& a : axes) a = a < 0 ? a + r : a;
  std::sort(axes.begin(), axes.end());
  for (size_t i = 1; i < axes.size(); ++i)
    if (axes[i] != axes[i - 1] + 1) no_fast("non-adjacent reduce axes");
  auto op = std::make_unique<ReduceOp>();
  op->t = &t;
  for (int64_t i = 0; i < r; ++i) {
    if (i < axes.front()) op->outer *= xb.shape[size_t(i)];
    else if (i <= axes.back()) op->mid *= xb.shape[size_t(i)];
    else op->inner *= xb.shape[size_t(i)];
  }
  op->x.b = kn.operands[0].index;
  op->x.dt = xb.dtype;
  op->x.st[0] = op->mid * op->inner;
  op->x.st[1] = op->inner;
  op->y.b = kn.outputs[0];
  op->y.dt = yb.dtype;
  op->y.st[0] = op->inner;
  return op;
}

std::unique_ptr<Op> make_rows(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const Binding& xb = bind_of(p, kn, 0);
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (!xb.is_dense() || !yb.is_dense() || xb.layout != Layout::Plain || yb.layout != Layout::Plain) no_fast("non-dense rows");
  const ir::Node n = node_of(kn);
  const int64_t r = int64_t(xb.shape.size());
  int64_t axis = n.attr_int("axis", -1);
  if (axis < 0) axis += r;
  auto op = std::make_unique<RowsOp>();
  op->t = &t;
  op->softmax = kn.kind == KernelKind::Softmax;
  int64_t trailing = 1;  // softmax rows are contiguous when every dim after the axis is 1
  for (int64_t i = axis + 1; i < r; ++i) trailing *= xb.shape[size_t(i)];
  if (op->softmax && trailing != 1) {
    auto sa = std::make_unique<SoftmaxAxisOp>();
    sa->t = &t;
    sa->len = xb.shape[size_t(axis)];
    sa->inner = trailing;
    sa->outer = numel(xb.shape) / (sa->len * sa->inner);
    for (StridedRef* s : {&sa->x, &sa->y}) {  // [outer, inner, len] over the dense [outer, len, inner]
      s->st[3] = sa->len * sa->inner, s->st[4] = 1, s->st[5] = sa->inner;
    }
    sa->x.b = kn.operands[0].index, sa->x.dt = xb.dtype;
    sa->y.b = kn.outputs[0], sa->y.dt = yb.dtype;
    return sa;
  }
  op->len = 1;
  for (int64_t i = axis; i < r; ++i) op->len *= xb.shape[size_t(i)];
  op->rows = numel(xb.shape) / op->len;
  op->x.b = kn.operands[0].index;
  op->x.dt = xb.dtype;
  op->x.st[0] = op->len;
  op->y.b = kn.outputs[0];
  op->y.dt = yb.dtype;
  op->y.st[0] = op->len;
  if (!op->softmax) {
    op->eps = n.attr_float("epsilon", 1e-5f);
    if (has_operand(kn, 1)) op->scale = weight_of(p, kn, 1);
    if (has_operand(kn, 2)) op->bias = weight_of(p, kn, 2);
    if ((!op->scale.empty() && int64_t(op->scale.size()) != op->len) || (!op->bias.empty() && int64_t(op->bias.size()) != op->len))
      no_fast("layer norm scale/bias not over the normalised extent");
  }
  return op;
}

}  // namespace vilrt::cpu
