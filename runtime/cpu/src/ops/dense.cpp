// Dense algebra: MatMul (batched, any rank, activation or weight operands, batch dims broadcast in
// full or in part) and Gemm (constant B, transposed at load).
#include "factories.h"

#include <algorithm>
#include <array>
#include <cstring>

namespace vilrt::cpu {
namespace {

class MatMulOp final : public Op {
 public:
  StridedRef a, b, y;
  std::vector<float> w[2];  // A / B when it is a weight (FP32; the ref's binding index is unused)
  int64_t batch = 1, m = 1, k = 1, n = 1;
  const KernelTable* t = nullptr;
  // An operand broadcasting only some batch dims ([2,1,M,K] x [1,3,K,N]): one matrix product per
  // output batch item at these element offsets of A, B and Y (empty: one strided batch).
  std::vector<std::array<int64_t, 3>> items;
  Strided operand(size_t i, const RunEnv& e) const {
    const StridedRef& r = i == 0 ? a : b;
    if (w[i].empty()) return r.at(e);
    Strided s;
    s.p = const_cast<float*>(w[i].data());
    s.dt = DType::F32;
    std::memcpy(s.st, r.st, sizeof(s.st));
    return s;
  }
  void run(const RunEnv& e) const override {
    if (items.empty()) {
      t->matmul(operand(0, e), operand(1, e), y.at(e), batch, m, k, n, e.ex);
      return;
    }
    const Strided sa = operand(0, e), sb = operand(1, e), sy = y.at(e);
    auto at = [](Strided s, int64_t off) {
      s.p = static_cast<uint8_t*>(s.p) + off * int64_t(plan::dtype_size(s.dt));
      return s;
    };
    for (const auto& it : items) t->matmul(at(sa, it[0]), at(sb, it[1]), at(sy, it[2]), 1, m, k, n, e.ex);
  }
  uint64_t weight_bytes() const override { return (w[0].size() + w[1].size()) * 4; }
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

namespace {

// One MatMul operand as (batch, rows, cols) with element strides: rank 1 is a row (A) or a column
// (B) vector; the batch dims (all but the last two) collapse into one stride, or broadcast (0).
struct MatView {
  Shape batch;
  std::vector<int64_t> bst;
  int64_t rows = 1, cols = 1, sr = 0, sc = 0;
};
MatView mat_view(const Shape& s, const std::vector<int64_t>& st, bool is_a) {
  MatView v;
  const size_t r = s.size();
  if (r == 1) {
    if (is_a) v.cols = s[0], v.sc = st[0];
    else v.rows = s[0], v.sr = st[0];
    return v;
  }
  v.rows = s[r - 2], v.cols = s[r - 1], v.sr = st[r - 2], v.sc = st[r - 1];
  v.batch.assign(s.begin(), s.end() - 2);
  v.bst.assign(st.begin(), st.end() - 2);
  return v;
}
// The one stride of the flattened batch index over `ob` (right-aligned against the output batch
// `yb`): 0 when ob is all ones (broadcast); NoFast when the operand broadcasts only some batch dims
// or its batch dims do not collapse into one stride.
// Whether ob (right-aligned against yb) broadcasts some batch dims but not all.
bool partial_broadcast(const Shape& yb, const Shape& ob) {
  if (numel(ob) == 1 || ob.size() > yb.size()) return false;
  for (size_t i = 0; i < ob.size(); ++i)
    if (ob[ob.size() - 1 - i] != yb[yb.size() - 1 - i]) return true;
  return numel(ob) != numel(yb);
}

// The element offset of each output batch item (row-major over yb) in an operand with batch dims
// ob (right-aligned; a dim of 1 broadcasts) and batch strides ost.
std::vector<int64_t> batch_offsets(const Shape& yb, const Shape& ob, const std::vector<int64_t>& ost) {
  std::vector<int64_t> r(size_t(numel(yb)), 0);
  const size_t lead = yb.size() - ob.size();
  for (int64_t item = 0; item < numel(yb); ++item) {
    int64_t rem = item, off = 0;
    for (size_t d = yb.size(); d-- > 0;) {
      const int64_t idx = rem % yb[d];
      rem /= yb[d];
      if (d >= lead && ob[d - lead] != 1) off += idx * ost[d - lead];
    }
    r[size_t(item)] = off;
  }
  return r;
}

int64_t batch_stride(const Shape& yb, const Shape& ob, const std::vector<int64_t>& ost, const std::string& what) {
  if (numel(ob) == 1) return 0;
  if (numel(ob) != numel(yb)) no_fast("matmul " + what + " broadcasts part of the batch");
  for (size_t i = 0; i < ob.size(); ++i)
    if (ob[ob.size() - 1 - i] != yb[yb.size() - 1 - i]) no_fast("matmul " + what + " broadcasts part of the batch");
  int64_t s0 = -1, expect = 0;
  for (size_t i = ob.size(); i-- > 0;) {
    if (ob[i] == 1) continue;
    if (s0 < 0) s0 = expect = ost[i];
    if (ost[i] != expect) no_fast("matmul " + what + " batch dims are not one stride");
    expect = ost[i] * ob[i];
  }
  return s0;
}

}  // namespace

std::unique_ptr<Op> make_matmul(const Plan& p, const Kernel& kn, const KernelTable& t) {
  // Operands: bindings (any rank, plain strides) or weights (held here in FP32).
  auto op = std::make_unique<MatMulOp>();
  op->t = &t;
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (yb.layout != Layout::Plain) no_fast("layout");
  MatView v[2];
  for (size_t i = 0; i < 2; ++i) {
    if (is_weight(kn, i)) {
      const Shape ws = weight_shape(p, kn, i);
      if (ws.empty()) no_fast("matmul of a scalar");
      std::vector<int64_t> st(ws.size(), 1);
      for (size_t d = ws.size() - 1; d-- > 0;) st[d] = st[d + 1] * ws[d + 1];
      v[i] = mat_view(ws, st, i == 0);
      op->w[i] = weight_of(p, kn, i);
    } else {
      const Binding& b = bind_of(p, kn, i);
      if (b.layout != Layout::Plain) no_fast("layout");
      if (b.shape.empty()) no_fast("matmul of a scalar");
      v[i] = mat_view(b.shape, b.strides, i == 0);
    }
  }
  op->m = v[0].rows;
  op->k = v[0].cols;
  op->n = v[1].cols;
  if (v[1].rows != op->k) no_fast("matmul inner extents differ");
  // the output: batch ++ [m] ++ [n], without m when A is a vector and without n when B is one
  auto rank_of = [&](size_t i) { return is_weight(kn, i) ? weight_shape(p, kn, i).size() : bind_of(p, kn, i).shape.size(); };
  const bool a_vec = rank_of(0) == 1, b_vec = rank_of(1) == 1;
  const size_t tail = size_t(!a_vec) + size_t(!b_vec);
  if (yb.shape.size() < tail) no_fast("matmul output rank");
  const Shape ybatch(yb.shape.begin(), yb.shape.end() - std::ptrdiff_t(tail));
  const std::vector<int64_t> ybst(yb.strides.begin(), yb.strides.end() - std::ptrdiff_t(tail));
  const bool partial = partial_broadcast(ybatch, v[0].batch) || partial_broadcast(ybatch, v[1].batch);
  if (!partial && numel(ybatch) != std::max(numel(v[0].batch), numel(v[1].batch))) no_fast("matmul batch extents");
  const int64_t ysr = a_vec ? 0 : yb.strides[yb.shape.size() - (b_vec ? 1 : 2)];
  const int64_t ysc = b_vec ? 0 : yb.strides.back();
  op->batch = numel(ybatch);
  auto fill = [&](StridedRef& r, uint32_t bi, DType dt, int64_t sb, int64_t s1, int64_t s2) {
    r.b = bi;
    r.dt = dt;
    r.st[0] = sb;
    r.st[1] = s1;
    r.st[2] = s2;
  };
  if (partial) {
    for (size_t i = 0; i < 2; ++i)
      for (size_t d = 0; d < v[i].batch.size(); ++d) {
        const int64_t od = v[i].batch[v[i].batch.size() - 1 - d];
        if (d >= ybatch.size() || (od != 1 && od != ybatch[ybatch.size() - 1 - d])) no_fast("matmul batch extents");
      }
    const auto oa = batch_offsets(ybatch, v[0].batch, v[0].bst), ob = batch_offsets(ybatch, v[1].batch, v[1].bst);
    const auto oy = batch_offsets(ybatch, ybatch, ybst);
    for (size_t it = 0; it < oa.size(); ++it) op->items.push_back({oa[it], ob[it], oy[it]});
    for (size_t i = 0; i < 2; ++i) {
      StridedRef& r = i == 0 ? op->a : op->b;
      if (is_weight(kn, i)) fill(r, 0, DType::F32, 0, v[i].sr, v[i].sc);
      else fill(r, kn.operands[i].index, bind_of(p, kn, i).dtype, 0, v[i].sr, v[i].sc);
    }
    fill(op->y, kn.outputs[0], yb.dtype, 0, ysr, ysc);
    return op;
  }
  for (size_t i = 0; i < 2; ++i) {
    const int64_t sb = batch_stride(ybatch, v[i].batch, v[i].bst, i == 0 ? "A" : "B");
    StridedRef& r = i == 0 ? op->a : op->b;
    if (is_weight(kn, i)) fill(r, 0, DType::F32, sb, v[i].sr, v[i].sc);
    else fill(r, kn.operands[i].index, bind_of(p, kn, i).dtype, sb, v[i].sr, v[i].sc);
  }
  fill(op->y, kn.outputs[0], yb.dtype, batch_stride(ybatch, ybatch, ybst, "Y"), ysr, ysc);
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
