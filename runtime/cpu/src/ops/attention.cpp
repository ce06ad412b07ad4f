// The fused attention blocks: SqueezeExcite, Eca, CoordAttention, GlobalQueryAttention.
#include "factories.h"

namespace vilrt::cpu {
namespace {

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
  const char* impl() const override {
    switch (kind) {
      case Kind::SE: return "squeeze_excite";
      case Kind::Eca: return "eca";
      case Kind::CA: return "coord_attention";
      case Kind::GQA: break;
    }
    return "global_query_attention";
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

}  // namespace

bool se_view(const Op& op, SeView& v) {
  const auto* a = dynamic_cast<const FusedAttnOp*>(&op);
  if (!a || a->kind != FusedAttnOp::Kind::SE) return false;
  v = {&a->x, a->s, a->w[0].data(), a->w[1].data(), a->w[2].data(), a->w[3].data(), &a->act, &a->gate};
  return true;
}

bool gqa_view(const Op& op, GqaView& v) {
  const auto* a = dynamic_cast<const FusedAttnOp*>(&op);
  if (!a || a->kind != FusedAttnOp::Kind::GQA) return false;
  v = {&a->q, &a->yo, &a->k, &a->v, a->b, a->d, a->n, a->scale};
  return true;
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

}  // namespace vilrt::cpu
