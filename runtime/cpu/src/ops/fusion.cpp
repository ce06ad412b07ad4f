// Backend-level fusions (ops.h fuse_ops): a 1x1 conv feeding a depthwise conv (and that one a project
// 1x1 conv) into one banded op; a squeeze-excite feeding a 1x1 conv into one op that folds the SE scale
// into the conv's weights.
#include "conv.h"
#include "factories.h"

namespace vilrt::cpu {
namespace {

class NoOp final : public Op {
 public:
  void run(const RunEnv&) const override {}
  const char* impl() const override { return "fused"; }
};

class PwDwOp final : public Op {
 public:
  std::unique_ptr<ConvOp> pw, dw, pj;  // pj: the project 1x1 conv, or null
  int64_t scratch = 0;
  void run(const RunEnv& e) const override {
    ConvArgs pa{pw->x.at(e), {}, {}, {}, {}};
    ConvArgs da{{}, pj ? Planes{} : dw->y.at(e), dw->res.at(e), dw->ga.at(e), dw->gb.at(e)};
    if (!pj) return pw->t->pw_dw(pw->d, pw->pk, dw->d, dw->a.data(), dw->bias.data(), pa, da, nullptr, nullptr, nullptr, e.ex);
    const ConvArgs ja{{}, pj->y.at(e), pj->res.at(e), pj->ga.at(e), pj->gb.at(e)};
    pw->t->pw_dw(pw->d, pw->pk, dw->d, dw->a.data(), dw->bias.data(), pa, da, &pj->d, &pj->pk, &ja, e.ex);
  }
  int64_t scratch_floats(int) const override { return scratch; }
  uint64_t weight_bytes() const override { return pw->weight_bytes() + dw->weight_bytes() + (pj ? pj->weight_bytes() : 0); }
  const char* impl() const override { return pj ? "pw_dw_pw" : "pw_dw"; }
};

class SePwOp final : public Op {
 public:
  std::unique_ptr<Op> se_op;  // owns what `se` points into
  SeView se;
  std::unique_ptr<ConvOp> pw;
  void run(const RunEnv& e) const override {
    const PlaneRef& x = *se.x;
    ConvArgs pa{{}, pw->y.at(e), pw->res.at(e), pw->ga.at(e), pw->gb.at(e)};
    pw->t->se_pw(x.at(e), x.c, x.h * x.w, se.s, se.w1, se.b1, se.w2, se.b2, *se.act, *se.gate, pw->d, pw->pk, pa, e.ex);
  }
  int64_t scratch_floats(int threads) const override {
    return std::max({se_op->scratch_floats(threads), pw->scratch_floats(threads), se_pw_scratch_floats(se.x->c, se.s, pw->pk)});
  }
  uint64_t weight_bytes() const override { return se_op->weight_bytes() + pw->weight_bytes(); }
  const char* impl() const override { return "se_pw"; }
};

}  // namespace

FuseCounts fuse_ops(const Plan& p, uint32_t first, std::vector<std::unique_ptr<Op>>& ops, const KernelTable& t) {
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
  // Whether a fused op that reads binding `in` while writing `out` could overwrite its own input:
  // the memory plan may give `out` the storage of `in`, dead after the first kernel in the unfused
  // order (plan inputs have storage of their own).
  auto may_alias = [&](uint32_t in, uint32_t out) {
    for (const auto& pi : p.inputs)
      if (root(pi.binding) == root(in)) return false;
    const Binding& xb = p.bindings[root(in)];
    const Binding& yb = p.bindings[root(out)];
    return xb.offset < yb.offset + yb.extent && yb.offset < xb.offset + xb.extent;
  };
  auto private_mid = [&](uint32_t mid) { return p.bindings[mid].view_of < 0 && !has_views[mid] && readers[mid] == 1; };
  FuseCounts fused;
  for (size_t i = 0; i + 1 < ops.size(); ++i) {
    // squeeze-excite -> direct 1x1 conv (one image, FP32 weights)
    SeView se;
    if (se_view(*ops[i], se)) {
      auto* b = dynamic_cast<ConvOp*>(ops[i + 1].get());
      const uint32_t mid = p.kernels[first + i].outputs[0];
      if (!b || b->depthwise || b->bf16 || b->winograd || b->x.b != mid || !private_mid(mid)) continue;
      const ConvDesc& d = b->d;
      if (d.n != 1 || d.kh != 1 || d.kw != 1 || d.sh != 1 || d.sw != 1 || d.pt != 0 || d.pl != 0 || d.groups != 1 || d.oh != d.h ||
          d.ow != d.w || d.cin != se.x->c || se.x->n != 1 || se.x->sc < d.h * d.w || may_alias(se.x->b, b->y.b))
        continue;
      auto f = std::make_unique<SePwOp>();
      f->se_op = std::move(ops[i]);
      f->se = se;
      f->pw.reset(static_cast<ConvOp*>(ops[i + 1].release()));
      ops[i] = std::make_unique<NoOp>();
      ops[i + 1] = std::move(f);
      ++fused.se_pw;
      ++i;
      continue;
    }
    auto* a = dynamic_cast<ConvOp*>(ops[i].get());
    auto* b = dynamic_cast<ConvOp*>(ops[i + 1].get());
    if (!a || !b || a->depthwise || a->bf16 || !b->depthwise) continue;
    const ConvDesc& d = a->d;
    const uint32_t mid = p.kernels[first + i].outputs[0];
    if (d.kh != 1 || d.kw != 1 || d.sh != 1 || d.sw != 1 || d.pt != 0 || d.pl != 0 || d.groups != 1 || d.oh != d.h || d.ow != d.w) continue;
    if (d.has_res || d.has_blend || b->x.b != mid || !private_mid(mid)) continue;
    // (the 1x1 output is never written: its channel stride, padded or not, does not matter)
    if (b->d.dh != 1 || b->d.dw != 1 || b->d.kh != b->d.kw || b->d.sh != b->d.sw) continue;
    if (may_alias(a->x.b, b->y.b)) continue;  // the banded op reads the 1x1 input while writing
    // Not onto narrow depthwise planes, whose path copies each band's rows once more, per channel:
    // the s2 blocks at 48x156 -> 24x78 (240 ch) and 24x78 -> 12x39 (672 ch), FP32 2 threads, two
    // alternating profiles fused / unfused: 1.40, 1.61 / 1.16, 1.53 ms and 2.34, 2.67 / 1.64, 2.02.
    if (b->d.ow <= kDwNarrowMax) continue;
    // The project 1x1 conv joins where it reads only the depthwise output and the whole band fits the
    // scratch (every channel: the project's reduction runs over all of them).
    ConvOp* c = i + 2 < ops.size() ? dynamic_cast<ConvOp*>(ops[i + 2].get()) : nullptr;
    const uint32_t dwo = p.kernels[first + i + 1].outputs[0];
    const bool project = c && !c->depthwise && !c->bf16 && !c->winograd && c->d.kh == 1 && c->d.kw == 1 && c->d.sh == 1 &&
                         c->d.sw == 1 && c->d.pt == 0 && c->d.pl == 0 && c->d.groups == 1 && c->d.oh == c->d.h && c->d.ow == c->d.w &&
                         c->x.b == dwo && private_mid(dwo) && !b->d.has_res && !b->d.has_blend &&
                         !may_alias(a->x.b, c->y.b) && pw_dw_geometry(t.conv_mr, d, b->d, true).fits;
    // Worth it only where the intermediate is large (memory-bound): LiteViLNet 384x1248 FP32, fused
    // against unfused per block, 2 threads: 72-ch s1 at 96x312 (8.6 MB) 1.62 against 2.08 ms, 672-ch
    // s2 at 24x78 (5 MB) 1.44 against 1.69 (before the narrow-plane rule above); the 120- and 672-ch
    // s1 blocks at 48x156 and 24x78 (3.6-5 MB) ran 1-20 % slower fused (the per-band depthwise calls
    // cost more than the traffic saved). With the project conv the depthwise tensor stays in scratch
    // too: from 2 MiB (FP16 storage, stage1.3's 4.3 MB block, pw + dw + project, 2 threads, two
    // alternating profiles unfused / fused: 1.79, 2.43 / 1.53, 1.88 ms; 1 thread level, 2.86, 2.58 /
    // 2.56, 2.61).
    const uint64_t mid_bytes = p.bindings[mid].extent;
    if (mid_bytes < (project ? (2u << 20) : b->d.sh == 2 ? (4u << 20) : (6u << 20))) continue;
    auto f = std::make_unique<PwDwOp>();
    f->pw.reset(static_cast<ConvOp*>(ops[i].release()));
    f->dw.reset(static_cast<ConvOp*>(ops[i + 1].release()));
    ops[i] = std::make_unique<NoOp>();
    if (project) {
      f->pj.reset(static_cast<ConvOp*>(ops[i + 2].release()));
      ops[i + 1] = std::make_unique<NoOp>();
      ++i;
      ++fused.pw_dw_pw;
    }
    f->scratch = pw_dw_scratch_floats(t, f->pw->d, f->dw->d, project);
    ops[i + 1] = std::move(f);
    ++fused.pw_dw;
    ++i;
  }
  return fused;
}

}  // namespace vilrt::cpu
