// Dense algebra: MatMul (batched, activations only) and Gemm (constant B, transposed at load).
#include "factories.h"

#include <algorithm>

namespace vilrt::cpu {
namespace {

class MatMulOp final : public Op {
 public:
  StridedRef a, b, y;
  int64_t batch = 1, m = 1, k = 1, n = 1;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->matmul(a.at(e), b.at(e), y.at(e), batch, m, k, n, e.ex); }
  const char* impl() const override { return "matmul"; }
};

class GemmOp final : public Op {
 public:
  StridedRef a, y;
  std::vector<float> bt, c;
  float alpha = 1, beta = 1;
  int64_t m = 1, k = 1, n = 1;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    t->gemm_bt(a.at(e), bt.data(), c.empty() ? nullptr : c.data(), alpha, beta, y.at(e), m, k, n, e.ex);
  }
  uint64_t weight_bytes() const override { return (bt.size() + c.size()) * 4; }
  const char* impl() const override { return "gemm_bt"; }
};

}  // namespace

std::unique_ptr<Op> make_matmul(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const Binding& ab = bind_of(p, kn, 0);
  const Binding& bb = bind_of(p, kn, 1);
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (ab.layout != Layout::Plain || bb.layout != Layout::Plain || yb.layout != Layout::Plain) no_fast("layout");
  if (ab.shape.size() < 2 || bb.shape.size() < 2 || ab.shape.size() > 3 || bb.shape.size() > 3 || yb.shape.size() != std::max(ab.shape.size(), bb.shape.size()))
    no_fast("matmul ranks other than 2/3");
  auto op = std::make_unique<MatMulOp>();
  op->t = &t;
  const auto& as = ab.shape;
  const auto& bs = bb.shape;
  op->m = as[as.size() - 2];
  op->k = as.back();
  op->n = bs.back();
  op->batch = yb.shape.size() == 3 ? yb.shape[0] : 1;
  auto fill = [&](StridedRef& r, uint32_t bi, const Binding& b) {
    r.b = bi;
    r.dt = b.dtype;
    const size_t rk = b.shape.size();
    r.st[0] = rk == 3 && b.shape[0] != 1 ? b.strides[0] : 0;
    r.st[1] = b.strides[rk - 2];
    r.st[2] = b.strides[rk - 1];
  };
  fill(op->a, kn.operands[0].index, ab);
  fill(op->b, kn.operands[1].index, bb);
  fill(op->y, kn.outputs[0], yb);
  return op;
}

std::unique_ptr<Op> make_gemm(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const ir::Node nd = node_of(kn);
  if (nd.attr_int("transA", 0)) no_fast("transA");
  const Binding& ab = bind_of(p, kn, 0);
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (ab.shape.size() != 2 || ab.strides[1] != 1 || yb.strides[1] != 1 || ab.layout != Layout::Plain || yb.layout != Layout::Plain) no_fast("layout");
  auto op = std::make_unique<GemmOp>();
  op->t = &t;
  op->m = ab.shape[0];
  op->k = ab.shape[1];
  op->n = yb.shape[1];
  op->alpha = nd.attr_float("alpha", 1.f);
  op->beta = nd.attr_float("beta", 1.f);
  const auto w = weight_of(p, kn, 1);
  const bool tb = nd.attr_int("transB", 0);
  op->bt.resize(size_t(op->n * op->k));
  for (int64_t j = 0; j < op->n; ++j)
    for (int64_t kk = 0; kk < op->k; ++kk) op->bt[size_t(j * op->k + kk)] = tb ? w[size_t(j * op->k + kk)] : w[size_t(kk * op->n + j)];
  if (has_operand(kn, 2)) {
    const Shape cs = weight_shape(p, kn, 2);
    const auto cv = weight_of(p, kn, 2);
    if (numel(cs) == op->n && (cs.size() == 1 || cs[0] == 1)) op->c = cv;
    else if (numel(cs) == 1) op->c.assign(size_t(op->n), cv[0]);
    else no_fast("gemm C not a row vector");
  }
  op->a.b = kn.operands[0].index;
  op->a.dt = ab.dtype;
  op->a.st[0] = ab.strides[0];
  op->y.b = kn.outputs[0];
  op->y.dt = yb.dtype;
  op->y.st[0] = yb.strides[0];
  return op;
}

}  // namespace vilrt::cpu
