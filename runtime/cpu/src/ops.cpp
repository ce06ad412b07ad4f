// The kernel-kind dispatch table of the CPU backend and the Op for each kind.
#include "ops.h"

#include <cmath>
#include <cstring>

#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::cpu {
namespace {

using plan::Binding;
using plan::Kernel;
using plan::KernelKind;
using plan::Layout;
using plan::Operand;
using plan::Plan;

struct NoFast {
  std::string why;
};
[[noreturn]] void no_fast(const std::string& why) { throw NoFast{why}; }

ir::Node node_of(const Kernel& kn) {
  ir::Node n;
  n.name = kn.name;
  n.attrs = kn.attrs;
  if (const auto& op = plan::kernel_kind_info(kn.kind).op) n.op = *op;
  return n;
}

const Binding& bind_of(const Plan& p, const Kernel& kn, size_t i) {
  if (i >= kn.operands.size() || kn.operands[i].type != Operand::Type::Binding) no_fast("operand " + std::to_string(i) + " is not a binding");
  return p.bindings[kn.operands[i].index];
}
bool has_operand(const Kernel& kn, size_t i) { return i < kn.operands.size() && kn.operands[i].type != Operand::Type::None; }
bool is_weight(const Kernel& kn, size_t i) { return i < kn.operands.size() && kn.operands[i].type == Operand::Type::Weight; }
std::vector<float> weight_of(const Plan& p, const Kernel& kn, size_t i) {
  if (!is_weight(kn, i)) no_fast("operand " + std::to_string(i) + " is not a weight");
  return p.weight(kn.operands[i].index).data;
}
Shape weight_shape(const Plan& p, const Kernel& kn, size_t i) {
  if (!is_weight(kn, i)) no_fast("operand " + std::to_string(i) + " is not a weight");
  return p.weight_refs[kn.operands[i].index].shape;
}

// A binding as planes (rank 2..4 with dense rows).
struct PlaneRef {
  uint32_t b = 0;
  DType dt = DType::F32;
  int64_t sn = 0, sc = 0, n = 1, c = 1, h = 1, w = 1;
  bool valid = false;
  Planes at(const RunEnv& e) const { return valid ? Planes{e.ptrs[b], dt, sn, sc} : Planes{}; }
};
PlaneRef planes_of(const Plan& p, uint32_t bi) {
  const Binding& b = p.bindings[bi];
  if (b.layout != Layout::Plain) no_fast(std::string("binding '") + b.name + "' has layout " + plan::to_string(b.layout));
  PlaneRef r;
  r.b = bi;
  r.dt = b.dtype;
  r.valid = true;
  const auto& s = b.shape;
  const auto& t = b.strides;
  if (s.size() == 4) {
    if ((s[3] > 1 && t[3] != 1) || (s[2] > 1 && t[2] != s[3])) no_fast("binding '" + b.name + "' rows are not dense");
    r.n = s[0]; r.c = s[1]; r.h = s[2]; r.w = s[3]; r.sn = t[0]; r.sc = t[1];
  } else if (s.size() == 3) {
    if (s[2] > 1 && t[2] != 1) no_fast("binding '" + b.name + "' rows are not dense");
    r.n = s[0]; r.c = s[1]; r.w = s[2]; r.sn = t[0]; r.sc = t[1];
  } else if (s.size() == 2) {
    r.n = s[0]; r.c = s[1]; r.sn = t[0]; r.sc = t[1];
  } else {
    no_fast("binding '" + b.name + "' has rank " + std::to_string(s.size()));
  }
  return r;
}
PlaneRef operand_planes(const Plan& p, const Kernel& kn, size_t i) {
  if (!has_operand(kn, i)) return {};
  bind_of(p, kn, i);
  return planes_of(p, kn.operands[i].index);
}

// A binding broadcast into a rank-6 index space of `out` dims.
struct StridedRef {
  uint32_t b = 0;
  DType dt = DType::F32;
  int64_t elem_off = 0;
  int64_t st[kMaxRank] = {0, 0, 0, 0, 0, 0};
  Strided at(const RunEnv& e) const {
    Strided s;
    s.p = e.ptrs[b] + elem_off * int64_t(plan::dtype_size(dt));
    s.dt = dt;
    std::memcpy(s.st, st, sizeof(st));
    return s;
  }
};
StridedRef strided_of(const Plan& p, uint32_t bi, const Shape& out) {
  const Binding& b = p.bindings[bi];
  if (b.layout != Layout::Plain) no_fast(std::string("binding '") + b.name + "' has layout " + plan::to_string(b.layout));
  if (out.size() > size_t(kMaxRank) || b.shape.size() > out.size()) no_fast("rank above 6");
  StridedRef r;
  r.b = bi;
  r.dt = b.dtype;
  const size_t off = size_t(kMaxRank) - out.size(), boff = out.size() - b.shape.size();
  for (size_t i = 0; i < b.shape.size(); ++i) {
    const int64_t od = out[boff + i];
    if (b.shape[i] != od && b.shape[i] != 1) no_fast("shapes do not broadcast");
    r.st[off + boff + i] = (b.shape[i] == 1 && od != 1) ? 0 : b.strides[i];
  }
  return r;
}
void dims6(const Shape& out, int64_t* d) {
  const size_t off = size_t(kMaxRank) - out.size();
  for (int i = 0; i < kMaxRank; ++i) d[i] = 1;
  for (size_t i = 0; i < out.size(); ++i) d[off + i] = out[i];
}
// Merges adjacent dims where every operand is contiguous across them (longer inner rows).
void collapse(int64_t* d, std::vector<StridedRef*> ops) {
  auto drop = [&](int i) {  // removes dim i (its extent already folded elsewhere)
    for (int j = i; j > 0; --j) {
      d[j] = d[j - 1];
      for (auto* o : ops) o->st[j] = o->st[j - 1];
    }
    d[0] = 1;
    for (auto* o : ops) o->st[0] = 0;
  };
  for (int i = kMaxRank - 2; i >= 0;) {
    if (d[i] == 1) {
      bool any = false;
      for (int j = 0; j < i; ++j) any |= d[j] != 1;
      if (!any) break;
      drop(i);
      continue;
    }
    if (d[i + 1] == 1) {
      d[i + 1] = d[i];
      for (auto* o : ops) o->st[i + 1] = o->st[i];
      drop(i);
      continue;
    }
    bool ok = true;
    for (auto* o : ops) ok = ok && o->st[i] == o->st[i + 1] * d[i + 1];
    if (!ok) { --i; continue; }
    d[i + 1] *= d[i];
    drop(i);
  }
}

Act act_of(const ir::Node& n) {  // FusedConv's epilogue activation
  Act a;
  a.kind = ir::activation_attr(ir::OpType::FusedConv, n.attrs, "activation");
  a.alpha = ir::attr_float(ir::OpType::FusedConv, n.attrs, "alpha");
  a.beta = ir::attr_float(ir::OpType::FusedConv, n.attrs, "beta");
  return a;
}

// ------------------------------------------------------------------ ops

class ConvOp final : public Op {
 public:
  ConvDesc d;
  PlaneRef x, y, res, ga, gb;
  bool depthwise = false;
  std::vector<float> a, bias;  // packed (GEMM) or plain (depthwise) weights
  std::vector<uint16_t> bf16w;  // BF16-pair packed weights when the BF16 kernel runs
  PackedConv pk;
  const KernelTable* t = nullptr;
  ConvFn bf16 = nullptr;
  int64_t scratch = 0;

  void run(const RunEnv& e) const override {
    ConvArgs args{x.at(e), y.at(e), res.at(e), ga.at(e), gb.at(e)};
    if (depthwise) t->conv_dw(d, a.data(), bias.data(), args, e.ex);
    else if (bf16) bf16(d, pk, args, e.ex);
    else t->conv_gemm(d, pk, args, e.ex);
  }
  int64_t scratch_floats(int) const override { return scratch; }
  uint64_t weight_bytes() const override { return (a.size() + bias.size()) * 4 + bf16w.size() * 2; }
};

std::unique_ptr<Op> make_conv(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const ir::Node n = node_of(kn);
  auto op = std::make_unique<ConvOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  op->res = operand_planes(p, kn, 3);
  if (has_operand(kn, 4) != has_operand(kn, 5)) no_fast("blend needs both A and B");
  op->ga = operand_planes(p, kn, 4);
  op->gb = operand_planes(p, kn, 5);
  const Shape ws = weight_shape(p, kn, 1);
  const std::vector<float> w = weight_of(p, kn, 1);
  const bool one_d = p.bindings[kn.operands[0].index].shape.size() == 3;
  const auto& xs = p.bindings[kn.operands[0].index].shape;
  const auto& ys = p.bindings[kn.outputs[0]].shape;
  if (xs.size() != 4 && !one_d) no_fast("conv input rank");
  const int sp = one_d ? 1 : 2;
  const auto strides = n.attr_ints("strides", std::vector<int64_t>(size_t(sp), 1));
  const auto dil = n.attr_ints("dilations", std::vector<int64_t>(size_t(sp), 1));
  const auto pads = n.attr_ints("pads", std::vector<int64_t>(size_t(2 * sp), 0));
  ConvDesc& d = op->d;
  d.n = xs[0];
  d.cin = xs[1];
  d.h = one_d ? 1 : xs[2];
  d.w = xs.back();
  d.cout = ys[1];
  d.oh = one_d ? 1 : ys[2];
  d.ow = ys.back();
  d.kh = one_d ? 1 : int(ws[2]);
  d.kw = int(ws.back());
  d.sh = one_d ? 1 : int(strides[0]);
  d.sw = int(strides.back());
  d.dh = one_d ? 1 : int(dil[0]);
  d.dw = int(dil.back());
  d.pt = one_d ? 0 : int(pads[0]);
  d.pl = one_d ? int(pads[0]) : int(pads[1]);
  d.groups = int(n.attr_int("group", 1));
  d.act = act_of(n);
  d.has_res = op->res.valid;
  d.has_blend = op->ga.valid;
  std::vector<float> b(size_t(d.cout), 0.f);
  if (has_operand(kn, 2)) b = weight_of(p, kn, 2);
  if (op->x.n != op->y.n) no_fast("batch mismatch");
  const int64_t cin_g = d.cin / d.groups, cout_g = d.cout / d.groups, K = cin_g * d.kh * d.kw;
  if (d.groups == d.cin && d.groups == d.cout && cin_g == 1 && !one_d) {
    op->depthwise = true;
    op->a = w;
    op->bias = b;
    return op;
  }
  const int MR = t.conv_mr;
  const int64_t cb = (cout_g + MR - 1) / MR;
  op->a.assign(size_t(d.groups * cb * K * MR), 0.f);
  op->bias.assign(size_t(d.groups * cb * MR), 0.f);
  for (int64_t g = 0; g < d.groups; ++g)
    for (int64_t co = 0; co < cout_g; ++co) {
      const int64_t c = co / MR, r = co % MR;
      op->bias[size_t((g * cb + c) * MR + r)] = b[size_t(g * cout_g + co)];
      const float* src = w.data() + (g * cout_g + co) * K;
      float* dst = op->a.data() + (g * cb + c) * K * MR + r;
      for (int64_t k = 0; k < K; ++k) dst[k * MR] = src[k];
    }
  op->pk = PackedConv{op->a.data(), op->bias.data(), MR, K, cb};
  op->scratch = conv_scratch_floats(t, d);
  return op;
}

// Switches a GEMM conv with enough work per packed element to the BF16 dot-product kernel.
void to_bf16(ConvOp& op, const KernelTable& t) {
  const ConvDesc& d = op.d;
  const int64_t cout_g = d.cout / d.groups, K = op.pk.k;
  if (op.depthwise || t.isa != rt::CpuIsa::Avx512 || cout_g < 32 || K < 64) return;
  const int MR = t.conv_mr;
  const int64_t cb = op.pk.cblocks, K2 = (K + 1) / 2;
  op.bf16w.assign(size_t(d.groups * cb * K2 * MR * 2), 0);
  for (int64_t gc = 0; gc < d.groups * cb; ++gc)
    for (int64_t k = 0; k < K; ++k)
      for (int r = 0; r < MR; ++r)
        op.bf16w[size_t(((gc * K2 + k / 2) * MR + r) * 2 + k % 2)] = float_to_bf16(op.a[size_t((gc * K + k) * MR + r)]);
  op.a.clear();
  op.a.shrink_to_fit();
  op.pk.a = reinterpret_cast<const float*>(op.bf16w.data());
  op.bf16 = conv_gemm_bf16_avx512();
  op.scratch = conv_bf16_scratch_floats(t, d);
}

class EwOp final : public Op {
 public:
  enum class Kind { Unary, Binary, Gate, Copy } kind = Kind::Copy;
  UnaryOp u = UnaryOp::Relu;
  BinaryOp bop = BinaryOp::Add;
  Act act;
  StridedRef in[3], out;
  int64_t dims[kMaxRank];
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    switch (kind) {
      case Kind::Unary: t->unary(u, act, in[0].at(e), out.at(e), dims, e.ex); break;
      case Kind::Binary: t->binary(bop, in[0].at(e), in[1].at(e), out.at(e), dims, e.ex); break;
      case Kind::Gate: t->gate_blend(in[0].at(e), in[1].at(e), in[2].at(e), out.at(e), dims, e.ex); break;
      case Kind::Copy: t->copy(in[0].at(e), out.at(e), dims, e.ex); break;
    }
  }
};

std::unique_ptr<Op> make_elementwise(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<EwOp>();
  op->t = &t;
  const Shape& os = p.bindings[kn.outputs.at(0)].shape;
  dims6(os, op->dims);
  op->out = strided_of(p, kn.outputs[0], os);
  const ir::Node n = node_of(kn);
  int nin = 1;
  const auto& info = plan::kernel_kind_info(kn.kind);
  const auto code = info.op ? ir::eltwise_code(*info.op, n.attrs) : std::nullopt;
  if (!code) no_fast(info.op == ir::OpType::Gelu ? "gelu approximate=" + ir::attr_string(n, "approximate") : "not element-wise");
  if (int(*code) < ir::kEwFirstBinary) {
    op->kind = EwOp::Kind::Unary;
    op->u = *code;
    if (*code == ir::EwCode::HardSigmoid) {
      op->act.alpha = ir::attr_float(n, "alpha");
      op->act.beta = ir::attr_float(n, "beta");
    }
  } else if (int(*code) < ir::kEwFirstTernary) {
    op->kind = EwOp::Kind::Binary;
    op->bop = *code;
    nin = 2;
  } else {
    op->kind = EwOp::Kind::Gate;
    nin = 3;
  }
  for (int i = 0; i < nin; ++i) {
    if (!has_operand(kn, size_t(i)) || kn.operands[size_t(i)].type != Operand::Type::Binding) no_fast("element-wise operand is not a binding");
    op->in[i] = strided_of(p, kn.operands[size_t(i)].index, os);
  }
  std::vector<StridedRef*> all{&op->out};
  for (int i = 0; i < nin; ++i) all.push_back(&op->in[i]);
  collapse(op->dims, all);
  return op;
}

// Slice / Transpose / Reorder (plain) / Copy (dense) / Identity: one strided copy.
std::unique_ptr<Op> make_copy(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<EwOp>();
  op->t = &t;
  op->kind = EwOp::Kind::Copy;
  const Binding& xb = bind_of(p, kn, 0);
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (xb.layout != Layout::Plain || yb.layout != Layout::Plain) no_fast("NC4HW4 reorder");
  const Shape& os = yb.shape;
  dims6(os, op->dims);
  op->out = strided_of(p, kn.outputs[0], os);
  StridedRef& in = op->in[0];
  in.b = kn.operands[0].index;
  in.dt = xb.dtype;
  const size_t off = size_t(kMaxRank) - os.size();
  if (kn.kind == KernelKind::Slice) {
    const ir::Node n = node_of(kn);
    const auto sd = ir::slice_dims(n, xb.shape);
    for (size_t i = 0; i < os.size(); ++i) {
      in.elem_off += sd[i].start * xb.strides[i];
      in.st[off + i] = sd[i].step * xb.strides[i];
    }
  } else if (kn.kind == KernelKind::Transpose) {
    const ir::Node n = node_of(kn);
    std::vector<int64_t> perm = n.attr_ints("perm");
    if (perm.empty())
      for (int64_t i = int64_t(xb.shape.size()) - 1; i >= 0; --i) perm.push_back(i);
    for (size_t i = 0; i < os.size(); ++i) in.st[off + i] = xb.strides[size_t(perm[i] < 0 ? perm[i] + int64_t(xb.shape.size()) : perm[i])];
  } else if (xb.shape == os) {  // Reorder / Identity-like
    for (size_t i = 0; i < os.size(); ++i) in.st[off + i] = xb.shape[i] == 1 ? 0 : xb.strides[i];
  } else {  // Copy: flat logical copy, both dense
    if (!xb.is_dense() || !yb.is_dense() || numel(xb.shape) != numel(os)) no_fast("non-dense reshape copy");
    for (int i = 0; i < kMaxRank; ++i) op->dims[i] = 1;
    op->dims[kMaxRank - 1] = numel(os);
    for (int i = 0; i < kMaxRank; ++i) op->out.st[i] = 0;
    op->out.st[kMaxRank - 1] = 1;
    in.st[kMaxRank - 1] = 1;
    return op;
  }
  collapse(op->dims, {&op->out, &op->in[0]});
  return op;
}

class ConcatOp final : public Op {
 public:
  std::vector<std::unique_ptr<EwOp>> parts;
  void run(const RunEnv& e) const override {
    for (const auto& c : parts) c->run(e);
  }
};

std::unique_ptr<Op> make_concat(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const Binding& yb = p.bindings[kn.outputs.at(0)];
  if (yb.layout != Layout::Plain) no_fast("NC4HW4 concat");
  const ir::Node n = node_of(kn);
  int64_t axis = n.attr_int("axis", 0);
  if (axis < 0) axis += int64_t(yb.shape.size());
  auto op = std::make_unique<ConcatOp>();
  int64_t pos = 0;
  for (size_t i = 0; i < kn.operands.size(); ++i) {
    const Binding& xb = bind_of(p, kn, i);
    if (xb.layout != Layout::Plain) no_fast("NC4HW4 concat input");
    auto c = std::make_unique<EwOp>();
    c->t = &t;
    c->kind = EwOp::Kind::Copy;
    const Shape& os = xb.shape;
    dims6(os, c->dims);
    c->in[0] = strided_of(p, kn.operands[i].index, os);
    c->out.b = kn.outputs[0];
    c->out.dt = yb.dtype;
    c->out.elem_off = pos * yb.strides[size_t(axis)];
    const size_t off = size_t(kMaxRank) - os.size();
    for (size_t d = 0; d < os.size(); ++d) c->out.st[off + d] = yb.strides[d];
    pos += xb.shape[size_t(axis)];
    collapse(c->dims, {&c->out, &c->in[0]});
    op->parts.push_back(std::move(c));
  }
  return op;
}

class BatchNormOp final : public Op {
 public:
  PlaneRef x, y;
  std::vector<float> s, b;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->channel_affine(x.at(e), y.at(e), x.n, x.c, x.h * x.w, s.data(), b.data(), e.ex); }
  uint64_t weight_bytes() const override { return (s.size() + b.size()) * 4; }
};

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

class PoolOp final : public Op {
 public:
  PlaneRef x, y;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->global_avg_pool(x.at(e), y.at(e), x.n, x.c, x.h * x.w, e.ex); }
};

class ReduceOp final : public Op {
 public:
  StridedRef x, y;
  int64_t outer = 1, mid = 1, inner = 1;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->reduce_mean3(x.at(e), y.at(e), outer, mid, inner, e.ex); }
};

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
};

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
  if (op->softmax && axis != r - 1) no_fast("softmax over a non-last axis");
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

class MatMulOp final : public Op {
 public:
  StridedRef a, b, y;
  int64_t batch = 1, m = 1, k = 1, n = 1;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override { t->matmul(a.at(e), b.at(e), y.at(e), batch, m, k, n, e.ex); }
};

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
};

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

// ONNX Resize coordinate transform (as the reference kernel).
double source_coord(const std::string& mode, int64_t i, int64_t in_len, int64_t out_len, double scale) {
  if (mode == "align_corners") return out_len == 1 ? 0.0 : double(i) * double(in_len - 1) / double(out_len - 1);
  if (mode == "asymmetric") return double(i) / scale;
  if (mode == "pytorch_half_pixel" && out_len == 1) return 0.0;
  return (double(i) + 0.5) / scale - 0.5;
}

class ResizeOp final : public Op {
 public:
  PlaneRef x, y;
  bool nearest = false;
  std::vector<int32_t> y0, y1, x0, x1;
  std::vector<float> wy, wx;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    ResizeTables tb{y0.data(), y1.data(), x0.data(), x1.data(), wy.data(), wx.data()};
    t->resize(x.at(e), y.at(e), x.n, x.c, x.h, x.w, y.h, y.w, tb, nearest, e.ex);
  }
  int64_t scratch_floats(int) const override { return resize_scratch_floats(x.w, y.w); }
};

std::unique_ptr<Op> make_resize(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const ir::Node n = node_of(kn);
  auto op = std::make_unique<ResizeOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  if (p.bindings[kn.operands[0].index].shape.size() != 4) no_fast("resize rank");
  if (op->x.n != op->y.n || op->x.c != op->y.c) no_fast("resize over N or C");
  const std::string mode = n.attr_string("mode", "linear"), ct = n.attr_string("coordinate_transformation_mode", "half_pixel");
  const std::string nm = n.attr_string("nearest_mode", "round_prefer_floor");
  if (mode != "linear" && mode != "nearest") no_fast("resize mode " + mode);
  op->nearest = mode == "nearest";
  const auto sc = n.attr_floats("scales");
  const double sh = sc.size() == 4 ? sc[2] : double(op->y.h) / double(op->x.h), sw = sc.size() == 4 ? sc[3] : double(op->y.w) / double(op->x.w);
  auto table = [&](int64_t in_len, int64_t out_len, double s, std::vector<int32_t>& i0, std::vector<int32_t>& i1, std::vector<float>& wt) {
    for (int64_t o = 0; o < out_len; ++o) {
      const double f = source_coord(ct, o, in_len, out_len, s);
      if (op->nearest) {
        int64_t i;
        if (nm == "floor") i = int64_t(std::floor(f));
        else if (nm == "ceil") i = int64_t(std::ceil(f));
        else if (nm == "round_prefer_ceil") i = int64_t(std::floor(f + 0.5));
        else i = int64_t(std::ceil(f - 0.5));
        i = std::clamp<int64_t>(i, 0, in_len - 1);
        i0.push_back(int32_t(i));
        i1.push_back(int32_t(i));
        wt.push_back(0.f);
        continue;
      }
      const double c = std::clamp(f, 0.0, double(in_len - 1));
      const int64_t a = int64_t(std::floor(c)), b = std::min(a + 1, in_len - 1);
      i0.push_back(int32_t(a));
      i1.push_back(int32_t(b));
      wt.push_back(float(c - double(a)));
    }
  };
  table(op->x.h, op->y.h, sh, op->y0, op->y1, op->wy);
  table(op->x.w, op->y.w, sw, op->x0, op->x1, op->wx);
  return op;
}

class FusedAttnOp final : public Op {
 public:
  enum class Kind { SE, Eca, CA, GQA } kind = Kind::SE;
  PlaneRef x, y, k, v;
  StridedRef q, yo;
  std::vector<float> w[6];
  int64_t s = 0, kk = 0, pad = 0, m = 0, d = 0, n = 0, b = 1;
  Act act, gate;
  float scale = 1.f;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    switch (kind) {
      case Kind::SE:
        t->squeeze_excite(x.at(e), y.at(e), x.n, x.c, x.h * x.w, s, w[0].data(), w[1].data(), w[2].data(), w[3].data(), act, gate, e.ex);
        break;
      case Kind::Eca: t->eca(x.at(e), y.at(e), x.n, x.c, x.h * x.w, w[0].data(), kk, pad, e.ex); break;
      case Kind::CA:
        t->coord_attention(x.at(e), y.at(e), x.n, x.c, x.h, x.w, m, w[0].data(), w[1].data(), w[2].data(), w[3].data(), w[4].data(),
                           w[5].data(), act, e.ex);
        break;
      case Kind::GQA: t->global_query_attention(q.at(e), k.at(e), v.at(e), yo.at(e), b, d, n, scale, e.ex); break;
    }
  }
  int64_t scratch_floats(int threads) const override {
    switch (kind) {
      case Kind::SE: return se_scratch_floats(x.n * x.c, s);
      case Kind::Eca: return eca_scratch_floats(x.n * x.c);
      case Kind::CA: return ca_scratch_floats(x.c, x.h, x.w, m);
      case Kind::GQA: return gqa_scratch_floats(d, n, threads);
    }
    return 0;
  }
  uint64_t weight_bytes() const override {
    uint64_t s = 0;
    for (const auto& v : w) s += v.size() * 4;
    return s;
  }
};

// String attribute `field` of fused op `op` as an activation (the op table's default when absent).
Act named_act(ir::OpType op, const ir::Node& n, const char* field, float alpha, float beta) {
  Act a;
  a.kind = ir::activation_attr(op, n.attrs, field);
  a.alpha = alpha;
  a.beta = beta;
  return a;
}

std::unique_ptr<Op> make_fused_attention(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const ir::Node n = node_of(kn);
  auto op = std::make_unique<FusedAttnOp>();
  op->t = &t;
  switch (kn.kind) {
    case KernelKind::SqueezeExcite: {
      op->kind = FusedAttnOp::Kind::SE;
      op->x = operand_planes(p, kn, 0);
      op->y = planes_of(p, kn.outputs.at(0));
      for (int i = 0; i < 4; ++i) op->w[i] = weight_of(p, kn, size_t(i + 1));
      op->s = weight_shape(p, kn, 1)[0];
      const float alpha = ir::attr_float(ir::OpType::SqueezeExcite, n.attrs, "alpha");
      const float beta = ir::attr_float(ir::OpType::SqueezeExcite, n.attrs, "beta");
      op->act = named_act(ir::OpType::SqueezeExcite, n, "activation", alpha, beta);
      op->gate = named_act(ir::OpType::SqueezeExcite, n, "gate", alpha, beta);
      break;
    }
    case KernelKind::Eca: {
      op->kind = FusedAttnOp::Kind::Eca;
      op->x = operand_planes(p, kn, 0);
      op->y = planes_of(p, kn.outputs.at(0));
      op->w[0] = weight_of(p, kn, 1);
      op->kk = weight_shape(p, kn, 1).back();
      op->pad = ir::eca_pad(n.attrs, op->kk);
      break;
    }
    case KernelKind::CoordAttention: {
      op->kind = FusedAttnOp::Kind::CA;
      op->x = operand_planes(p, kn, 0);
      op->y = planes_of(p, kn.outputs.at(0));
      for (int i = 0; i < 6; ++i) op->w[i] = weight_of(p, kn, size_t(i + 1));
      op->m = weight_shape(p, kn, 1)[0];
      // no alpha / beta: a HardSigmoid hidden activation takes the HardSigmoid op's defaults
      op->act = named_act(ir::OpType::CoordAttention, n, "activation", ir::attr_float(ir::OpType::HardSigmoid, {}, "alpha"),
                          ir::attr_float(ir::OpType::HardSigmoid, {}, "beta"));
      break;
    }
    case KernelKind::GlobalQueryAttention: {
      op->kind = FusedAttnOp::Kind::GQA;
      const Binding& qb = bind_of(p, kn, 0);
      const Binding& kb = bind_of(p, kn, 1);
      const Binding& yb = p.bindings[kn.outputs.at(0)];
      op->b = kb.shape[0];
      op->d = kb.shape[1];
      op->n = numel(kb.shape) / (op->b * op->d);
      if (!qb.is_dense() || !yb.is_dense() || numel(qb.shape) != op->b * op->d) no_fast("gqa q layout");
      op->q.b = kn.operands[0].index;
      op->q.dt = qb.dtype;
      op->q.st[0] = op->d;
      op->q.st[1] = 1;
      op->yo.b = kn.outputs[0];
      op->yo.dt = yb.dtype;
      op->yo.st[0] = op->d;
      op->yo.st[1] = 1;
      auto kv = [&](size_t i) {
        const Binding& bb = bind_of(p, kn, i);
        if (bb.layout != Layout::Plain) no_fast("gqa k/v layout");
        // positions must be contiguous within a channel
        int64_t expect = 1;
        for (size_t dd = bb.shape.size(); dd-- > 2;) {
          if (bb.shape[dd] > 1 && bb.strides[dd] != expect) no_fast("gqa k/v positions not contiguous");
          expect *= bb.shape[dd];
        }
        PlaneRef r;
        r.b = kn.operands[i].index;
        r.dt = bb.dtype;
        r.sn = bb.strides[0];
        r.sc = bb.strides[1];
        r.valid = true;
        return r;
      };
      op->k = kv(1);
      op->v = kv(2);
      op->scale = n.attr_float("scale", 1.f);
      break;
    }
    default: no_fast("not a fused attention kind");
  }
  return op;
}

// The reference fallback: reads operands through their bindings, runs ref::run_node, writes back.
// Allocates; used only for kernel shapes without a fast path (counted in describe()).
class GenericOp final : public Op {
 public:
  const Plan* p = nullptr;
  uint32_t k = 0;
  std::vector<Tensor> weights;  // by operand index (empty when a binding)
  void run(const RunEnv& e) const override {
    const Kernel& kn = p->kernels[k];
    std::vector<Tensor> owned(kn.operands.size());
    std::vector<const Tensor*> ins;
    for (size_t i = 0; i < kn.operands.size(); ++i) {
      const Operand& o = kn.operands[i];
      if (o.type == Operand::Type::None) { ins.push_back(nullptr); continue; }
      if (o.type == Operand::Type::Weight) { ins.push_back(&weights[i]); continue; }
      const Binding& b = p->bindings[o.index];
      owned[i] = plan_exec::read_binding(b, e.ptrs[o.index] - b.offset);
      ins.push_back(&owned[i]);
    }
    const Binding& ob = p->bindings[kn.outputs[0]];
    Tensor y;
    if (!plan::kernel_kind_info(kn.kind).op) {
      y = *ins.at(0);
      y.shape = ob.shape;
    } else {
      ir::Node n = node_of(kn);
      n.outputs = {ob.name};
      y = std::move(ref::run_node(n, ins).at(0));
    }
    plan_exec::write_binding(ob, y, e.ptrs[kn.outputs[0]] - ob.offset);
  }
  bool generic() const override { return true; }
  uint64_t weight_bytes() const override {
    uint64_t s = 0;
    for (const auto& w : weights) s += uint64_t(w.size()) * 4;
    return s;
  }
};

std::unique_ptr<Op> make_generic(const Plan& p, uint32_t k) {
  auto op = std::make_unique<GenericOp>();
  op->p = &p;
  op->k = k;
  const Kernel& kn = p.kernels[k];
  op->weights.resize(kn.operands.size());
  for (size_t i = 0; i < kn.operands.size(); ++i)
    if (kn.operands[i].type == Operand::Type::Weight) op->weights[i] = p.weight(kn.operands[i].index);
  return op;
}

class NoOp final : public Op {
 public:
  void run(const RunEnv&) const override {}
};

class PwDwOp final : public Op {
 public:
  std::unique_ptr<ConvOp> pw, dw;
  int64_t scratch = 0;
  void run(const RunEnv& e) const override {
    ConvArgs pa{pw->x.at(e), {}, {}, {}, {}};
    ConvArgs da{{}, dw->y.at(e), dw->res.at(e), dw->ga.at(e), dw->gb.at(e)};
    pw->t->pw_dw(pw->d, pw->pk, dw->d, dw->a.data(), dw->bias.data(), pa, da, e.ex);
  }
  int64_t scratch_floats(int) const override { return scratch; }
  uint64_t weight_bytes() const override { return pw->weight_bytes() + dw->weight_bytes(); }
};

using Maker = std::unique_ptr<Op> (*)(const Plan&, const Kernel&, const KernelTable&);

std::unique_ptr<Op> make_pool(const Plan& p, const Kernel& kn, const KernelTable& t) {
  auto op = std::make_unique<PoolOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  if (p.bindings[kn.operands[0].index].shape.size() < 3) no_fast("pool rank");
  return op;
}

// The dispatch table, by plan kernel kind (checked complete by tests/cpu).
struct Row {
  KernelKind kind;
  Maker make;
};
// Every kind but the element-wise ones (whose op has an element-wise code in the op table: they all
// run make_elementwise). tests/cpu checks that every kind has a maker.
constexpr Row kTable[] = {
    {KernelKind::Conv2d, make_conv},          {KernelKind::ConvDepthwise, make_conv},     {KernelKind::ConvPointwise, make_conv},
    {KernelKind::Conv1d, make_conv},          {KernelKind::Gemm, make_gemm},              {KernelKind::MatMul, make_matmul},
    {KernelKind::GlobalAveragePool, make_pool}, {KernelKind::ReduceMean, make_reduce_mean}, {KernelKind::Softmax, make_rows},
    {KernelKind::LayerNorm, make_rows},       {KernelKind::BatchNorm, make_batchnorm},    {KernelKind::Concat, make_concat},
    {KernelKind::Slice, make_copy},           {KernelKind::Transpose, make_copy},         {KernelKind::Resize, make_resize},
    {KernelKind::Copy, make_copy},            {KernelKind::Reorder, make_copy},           {KernelKind::SqueezeExcite, make_fused_attention},
    {KernelKind::Eca, make_fused_attention},  {KernelKind::CoordAttention, make_fused_attention},
    {KernelKind::GlobalQueryAttention, make_fused_attention},
};

Maker maker_for(KernelKind k) {
  for (const auto& r : kTable)
    if (r.kind == k) return r.make;
  const auto& op = plan::kernel_kind_info(k).op;
  if (op && ir::is_eltwise_op(*op)) return make_elementwise;
  return nullptr;
}

}  // namespace

std::unique_ptr<Op> make_op(const Plan& p, uint32_t k, const KernelTable& t, int, bool bf16) {
  const Kernel& kn = p.kernels[k];
  Maker m = maker_for(kn.kind);
  if (m) {
    try {
      if (bf16 && plan::is_conv_kind(kn.kind)) {
        auto op = make_conv(p, kn, t);
        to_bf16(*static_cast<ConvOp*>(op.get()), t);
        return op;
      }
      return m(p, kn, t);
    } catch (const NoFast&) {
    }
  }
  return make_generic(p, k);
}

std::optional<Plan> relayout_plain(const Plan& p, int* count) {
  int n = 0;
  for (const auto& b : p.bindings) n += b.layout == Layout::NC4HW4;
  *count = n;
  if (n == 0) return std::nullopt;
  Plan q;
  q.format_version = p.format_version;
  q.model_name = p.model_name;
  q.backend = p.backend;
  q.fp16 = p.fp16;
  q.inputs = p.inputs;
  q.outputs = p.outputs;
  q.bindings = p.bindings;
  q.kernels = p.kernels;
  q.memory = p.memory;
  q.weight_refs = p.weight_refs;
  for (size_t i = 0; i < q.bindings.size(); ++i) {
    Binding& b = q.bindings[i];
    if (b.layout != Layout::NC4HW4) continue;
    if (b.view_of >= 0) {
      const Binding& parent = p.bindings[size_t(b.view_of)];
      // only channel slices (same N, H, W) of a packed parent, at a channel offset that is a multiple of 4
      if (parent.layout != Layout::NC4HW4 || parent.shape.size() != 4 || b.shape.size() != 4 || b.shape[0] != parent.shape[0] ||
          b.shape[2] != parent.shape[2] || b.shape[3] != parent.shape[3] || b.strides != parent.strides)
        return std::nullopt;
      const uint64_t es = plan::dtype_size(b.dtype), plane = uint64_t(b.shape[2] * b.shape[3]) * es;
      if ((b.offset - parent.offset) % (4 * plane)) return std::nullopt;
      b.strides = plan::dense_strides(Layout::Plain, parent.shape);
    } else {
      if (!b.is_dense()) return std::nullopt;
      b.strides = plan::dense_strides(Layout::Plain, b.shape);
    }
    b.layout = Layout::Plain;
  }
  // A plain view of packed storage (a reshape of an NC4HW4 tensor) maps elements differently once the
  // parent is plain: refuse.
  for (size_t i = 0; i < p.bindings.size(); ++i) {
    const Binding& b = p.bindings[i];
    if (b.view_of >= 0 && b.layout == Layout::Plain && p.bindings[size_t(b.view_of)].layout == Layout::NC4HW4) return std::nullopt;
  }
  q.weights = p.weights;  // ops decode their weights at construction; the caller frees this afterwards
  return q;
}

int fuse_ops(const Plan& p, uint32_t first, std::vector<std::unique_ptr<Op>>& ops, const KernelTable& t) {
  auto root = [&](uint32_t b) {
    while (p.bindings[b].view_of >= 0) b = uint32_t(p.bindings[b].view_of);
    return b;
  };
  std::vector<int> readers(p.bindings.size(), 0);
  for (const auto& k : p.kernels)
    for (const auto& o : k.operands)
      if (o.type == Operand::Type::Binding) ++readers[root(o.index)];
  for (const auto& o : p.outputs) readers[root(o.binding)] += 1000;
  std::vector<bool> has_views(p.bindings.size(), false);
  for (const auto& b : p.bindings)
    if (b.view_of >= 0) has_views[size_t(b.view_of)] = true;
  int fused = 0;
  for (size_t i = 0; i + 1 < ops.size(); ++i) {
    auto* a = dynamic_cast<ConvOp*>(ops[i].get());
    auto* b = dynamic_cast<ConvOp*>(ops[i + 1].get());
    if (!a || !b || a->depthwise || a->bf16 || !b->depthwise) continue;
    const ConvDesc& d = a->d;
    const uint32_t mid = p.kernels[first + i].outputs[0];
    if (d.kh != 1 || d.kw != 1 || d.sh != 1 || d.sw != 1 || d.pt != 0 || d.pl != 0 || d.groups != 1 || d.oh != d.h || d.ow != d.w) continue;
    if (d.has_res || d.has_blend || b->x.b != mid || p.bindings[mid].view_of >= 0 || has_views[mid] || readers[mid] != 1) continue;
    if (a->y.sc != d.oh * d.ow || b->d.dh != 1 || b->d.dw != 1 || b->d.kh != b->d.kw || b->d.sh != b->d.sw) continue;
    // The memory plan may give the depthwise output the storage of the 1x1 conv's input (dead after
    // kernel i in the unfused order); the banded op still reads that input while writing, so skip.
    const Binding& xin = p.bindings[root(a->x.b)];
    const Binding& yout = p.bindings[root(b->y.b)];
    const bool input_is_plan_input = [&] {
      for (const auto& in : p.inputs)
        if (root(in.binding) == root(a->x.b)) return true;
      return false;
    }();
    if (!input_is_plan_input && xin.offset < yout.offset + yout.extent && yout.offset < xin.offset + xin.extent) continue;
    // Worth it only where the intermediate is large (memory-bound) and the band halo is cheap
    // (bench_cpu_kernels BM_PwDw: 16->64 s2 at 192x624 2.1x faster; small s1 cases gain nothing).
    const uint64_t mid_bytes = p.bindings[mid].extent;
    if (mid_bytes < (b->d.sh == 2 ? (4u << 20) : (16u << 20))) continue;
    auto f = std::make_unique<PwDwOp>();
    f->pw.reset(static_cast<ConvOp*>(ops[i].release()));
    f->dw.reset(static_cast<ConvOp*>(ops[i + 1].release()));
    f->scratch = pw_dw_scratch_floats(t, f->pw->d, f->dw->d);
    ops[i] = std::make_unique<NoOp>();
    ops[i + 1] = std::move(f);
    ++fused;
    ++i;
  }
  return fused;
}

bool has_fast_path(const Plan& p, uint32_t k, std::string* why) {
  const Kernel& kn = p.kernels[k];
  Maker m = maker_for(kn.kind);
  if (!m) {
    if (why) *why = "no CPU kernel for this kind";
    return false;
  }
  try {
    m(p, kn, kernel_table_scalar());
    return true;
  } catch (const NoFast& e) {
    if (why) *why = e.why;
    return false;
  }
}

}  // namespace vilrt::cpu
