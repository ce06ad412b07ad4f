// Element-wise and data-movement kernels: unary / binary / gate blend, and Slice / Transpose /
// Reorder / Copy / Concat as strided copies.
#include "factories.h"

#include <cstring>

namespace vilrt::cpu {
namespace {

class EwOp final : public Op {
 public:
  enum class Kind { Unary, Binary, Gate, Copy } kind = Kind::Copy;
  UnaryOp u = UnaryOp::Relu;
  BinaryOp bop = BinaryOp::Add;
  Act act;
  StridedRef in[3], out;
  std::vector<float> w[3];  // operand i when it is a weight (FP32; in[i] then holds its strides only)
  int64_t dims[kMaxRank];
  const KernelTable* t = nullptr;
  Strided operand(int i, const RunEnv& e) const {
    if (w[i].empty()) return in[i].at(e);
    Strided s;
    s.p = const_cast<float*>(w[i].data());
    s.dt = DType::F32;
    std::memcpy(s.st, in[i].st, sizeof(s.st));
    return s;
  }
  void run(const RunEnv& e) const override {
    switch (kind) {
      case Kind::Unary: t->unary(u, act, operand(0, e), out.at(e), dims, e.ex); break;
      case Kind::Binary: t->binary(bop, operand(0, e), operand(1, e), out.at(e), dims, e.ex); break;
      case Kind::Gate: t->gate_blend(operand(0, e), operand(1, e), operand(2, e), out.at(e), dims, e.ex); break;
      case Kind::Copy: t->copy(in[0].at(e), out.at(e), dims, e.ex); break;
    }
  }
  uint64_t weight_bytes() const override { return (w[0].size() + w[1].size() + w[2].size()) * 4; }
  const char* impl() const override {
    switch (kind) {
      case Kind::Unary: return "unary";
      case Kind::Binary: return "binary";
      case Kind::Gate: return "gate_blend";
      case Kind::Copy: break;
    }
    return "copy";
  }
};

class ConcatOp final : public Op {
 public:
  std::vector<std::unique_ptr<EwOp>> parts;
  void run(const RunEnv& e) const override {
    for (const auto& c : parts) c->run(e);
  }
  const char* impl() const override { return "copy"; }  // one strided copy per input
};

}  // namespace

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
    if (!has_operand(kn, size_t(i))) no_fast("element-wise operand missing");
    if (is_weight(kn, size_t(i))) {  // a constant operand (a scale, a bias): held here, broadcast like a binding
      const Shape ws = weight_shape(p, kn, size_t(i));
      if (ws.size() > os.size()) no_fast("weight operand of higher rank than the output");
      int64_t st = 1;
      const size_t off = size_t(kMaxRank) - os.size(), woff = os.size() - ws.size();
      for (size_t d = ws.size(); d-- > 0;) {
        if (ws[d] != os[woff + d] && ws[d] != 1) no_fast("shapes do not broadcast");
        op->in[i].st[off + woff + d] = ws[d] == 1 ? 0 : st;
        st *= ws[d];
      }
      op->w[i] = weight_of(p, kn, size_t(i));
      continue;
    }
    if (kn.operands[size_t(i)].type != Operand::Type::Binding) no_fast("element-wise operand is not a binding");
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

}  // namespace vilrt::cpu
