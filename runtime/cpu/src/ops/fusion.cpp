// Backend-level fusions (ops.h fuse_ops): a 1x1 conv or a row-mode dense conv feeding a depthwise conv
// (and that one a project 1x1 conv) into one banded op; a squeeze-excite feeding a 1x1 conv into one
// op that folds the SE scale into the conv's weights (and runs the depthwise conv before it, which pools
// the SE input in its epilogue); a global-query attention's K and V projections folded into it.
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
  std::unique_ptr<ConvOp> pw, dw, pj;  // pw: the producer (1x1 or dense); pj: the project 1x1 conv, or null
  int64_t scratch = 0;
  bool res_mid = false;  // pj's residual is pw's output, read from the band's scratch (never written)
  void run(const RunEnv& e) const override {
    ConvArgs pa{pw->x.at(e), {}, {}, {}, {}};
    ConvArgs da{{}, pj ? Planes{} : dw->y.at(e), dw->res.at(e), dw->ga.at(e), dw->gb.at(e)};
    if (!pj) return pw->t->pw_dw(pw->d, pw->pk, dw->d, dw->a.data(), dw->bias.data(), pa, da, nullptr, nullptr, nullptr, e.ex);
    const ConvArgs ja{{}, pj->y.at(e), res_mid ? Planes{} : pj->res.at(e), pj->ga.at(e), pj->gb.at(e)};
    pw->t->pw_dw(pw->d, pw->pk, dw->d, dw->a.data(), dw->bias.data(), pa, da, &pj->d, &pj->pk, &ja, e.ex);
  }
  int64_t scratch_floats(int) const override { return scratch; }
  uint64_t weight_bytes() const override { return pw->weight_bytes() + dw->weight_bytes() + (pj ? pj->weight_bytes() : 0); }
  const char* impl() const override {
    if (pw_dw_dense(pw->d)) return pj ? "conv_dw_pw" : "conv_dw";
    return pj ? "pw_dw_pw" : "pw_dw";
  }
};

class SePwOp final : public Op {
 public:
  std::unique_ptr<Op> se_op;  // owns what `se` points into
  SeView se;
  std::unique_ptr<ConvOp> pw;
  // The depthwise conv that writes the SE input, or null: run here with its epilogue pooling the
  // planes (ConvArgs::pool, into scratch after se_pw's), so the SE does not read its input back.
  std::unique_ptr<ConvOp> dw;
  void run(const RunEnv& e) const override {
    const PlaneRef& x = *se.x;
    ConvArgs pa{{}, pw->y.at(e), pw->res.at(e), pw->ga.at(e), pw->gb.at(e)};
    const float* psum = nullptr;
    int64_t row_blocks = 1;
    if (dw) {
      float* pool = e.ex.scratch[0] + se_pw_pool_offset(x.c, se.s, pw->pk);
      ConvArgs da{dw->x.at(e), dw->y.at(e), dw->res.at(e), dw->ga.at(e), dw->gb.at(e), pool};
      dw->t->conv_dw(dw->d, dw->a.data(), dw->bias.data(), da, e.ex);
      psum = pool;
      row_blocks = dw_row_blocks(dw->d, e.ex.pool->threads());
    }
    pw->t->se_pw(x.at(e), x.c, x.h * x.w, se.s, se.w1, se.b1, se.w2, se.b2, *se.act, *se.gate, pw->d, pw->pk, pa, psum, row_blocks, e.ex);
  }
  int64_t scratch_floats(int threads) const override {
    const int64_t pool = dw ? se_pw_pool_offset(se.x->c, se.s, pw->pk) + se.x->c * dw->d.oh + 64 : 0;
    return std::max({se_op->scratch_floats(threads), pw->scratch_floats(threads), se_pw_scratch_floats(se.x->c, se.s, pw->pk), pool});
  }
  uint64_t weight_bytes() const override { return se_op->weight_bytes() + pw->weight_bytes() + (dw ? dw->weight_bytes() : 0); }
  const char* impl() const override { return dw ? "dw_se_pw" : "se_pw"; }
};

// A global-query attention whose K and V are 1x1 convs of (say) g, read by nothing else, computed
// without them: softmax_p(q . (Wk g_p + bk)) = softmax_p((Wk^T q) . g_p) (the bias adds a constant to
// every score), and sum_p alpha_p (Wv g_p + bv) = Wv (sum_p alpha_p g_p) + bv (the alphas sum to 1).
// So qk = Wk^T (scale q) (gemm_bt), u = the attention of qk over the conv inputs themselves
// (global_query_attention, scale 1) and y = Wv u + bv (gemm_bt): neither K nor V (d x n each) is
// computed, written or read.
class GqaKvOp final : public Op {
 public:
  std::unique_ptr<Op> gqa_op;  // owns what `g` points into
  GqaView g;
  std::unique_ptr<ConvOp> wk, wv;
  std::vector<float> wkt, wvm, bv;  // Wk^T [cin][d], Wv [d][cin], bv [d]
  int64_t cin = 0;
  int64_t base(int threads) const { return (gqa_scratch_floats(cin, g.n, threads) + 15) / 16 * 16; }
  void run(const RunEnv& e) const override {
    const KernelTable& t = *wk->t;
    float* qk = e.ex.scratch[0] + base(e.ex.pool->threads());
    float* u = qk + (cin + 15) / 16 * 16;
    Strided sq, su;
    sq.p = qk, sq.st[0] = cin, sq.st[1] = 1;
    su.p = u, su.st[0] = cin, su.st[1] = 1;
    t.gemm_bt(g.q->at(e), wkt.data(), nullptr, g.scale, 0.f, sq, 1, g.d, cin, e.ex);
    t.global_query_attention(sq, wk->x.at(e), wv->x.at(e), su, 1, cin, g.n, 1.f, e.ex);
    t.gemm_bt(su, wvm.data(), bv.data(), 1.f, 1.f, g.y->at(e), 1, cin, g.d, e.ex);
  }
  int64_t scratch_floats(int threads) const override { return base(threads) + 2 * ((cin + 15) / 16 * 16) + 64; }
  uint64_t weight_bytes() const override { return (wkt.size() + wvm.size() + bv.size()) * 4; }
  const char* impl() const override { return "gqa_kv_folded"; }
};

// Whether conv c is a plain 1x1 projection (no activation or epilogue, one image) whose output is
// binding `out`.
bool plain_projection(const ConvOp* c, uint32_t out) {
  if (!c || c->depthwise || c->winograd || c->y.b != out) return false;
  const ConvDesc& d = c->d;
  return d.n == 1 && conv_direct_1x1(d) && d.groups == 1 && d.act.kind == Activation::None && !d.has_res && !d.has_blend;
}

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
  // Whether a kernel in (from, to) writes storage that binding b occupies (b then does not survive
  // until kernel `to` in the memory plan; plan inputs have storage of their own). Views compare their
  // own byte ranges: a concat's other slices may be written meanwhile.
  auto overwritten_between = [&](uint32_t b, size_t from, size_t to) {
    for (const auto& pi : p.inputs)
      if (root(pi.binding) == root(b)) return false;
    const Binding& xb = p.bindings[b];
    for (size_t m = from + 1; m < to; ++m)
      for (uint32_t o : p.kernels[first + m].outputs) {
        const Binding& yb = p.bindings[o];
        if (xb.offset < yb.offset + yb.extent && yb.offset < xb.offset + xb.extent) return true;
      }
    return false;
  };
  // Global-query attention over two 1x1 projections (K, V) of earlier kernels: folded (GqaKvOp),
  // where the projections' inputs are still intact when the attention runs (exports order these
  // kernels differently: the projections may run long before the attention).
  for (size_t j = 2; j < ops.size(); ++j) {
    GqaView g;
    if (!gqa_view(*ops[j], g) || g.b != 1) continue;
    // K and V may be reshape views of the conv outputs ([1, d, h, w] as [1, d, n]); the attention must
    // be the only reader of each (readers counts a view's reads on its root).
    const uint32_t kb = root(g.k->b), vb = root(g.v->b);
    if (kb == vb || readers[kb] != 1 || readers[vb] != 1) continue;
    size_t ki = j, vi = j;
    for (size_t m = 0; m < j; ++m) {
      auto* c = dynamic_cast<ConvOp*>(ops[m].get());
      if (c && c->y.b == kb) ki = m;
      if (c && c->y.b == vb) vi = m;
    }
    if (ki == j || vi == j) continue;
    auto* k = static_cast<ConvOp*>(ops[ki].get());
    auto* v = static_cast<ConvOp*>(ops[vi].get());
    if (!plain_projection(k, kb) || !plain_projection(v, vb)) continue;
    if (k->d.cin != v->d.cin || k->d.cout != g.d || v->d.cout != g.d || k->d.oh * k->d.ow != g.n || v->d.oh * v->d.ow != g.n) continue;
    if (overwritten_between(k->x.b, ki, j) || overwritten_between(v->x.b, vi, j)) continue;
    auto f = std::make_unique<GqaKvOp>();
    f->cin = k->d.cin;
    const std::vector<float> wkm = gemm_weights(*k);
    f->wkt.assign(size_t(f->cin * g.d), 0.f);
    for (int64_t r = 0; r < g.d; ++r)
      for (int64_t c = 0; c < f->cin; ++c) f->wkt[size_t(c * g.d + r)] = wkm[size_t(r * f->cin + c)];
    f->wvm = gemm_weights(*v);
    f->bv.assign(v->bias.begin(), v->bias.begin() + g.d);
    f->wk.reset(static_cast<ConvOp*>(ops[ki].release()));
    f->wv.reset(static_cast<ConvOp*>(ops[vi].release()));
    f->g = g;
    f->gqa_op = std::move(ops[j]);
    ops[ki] = std::make_unique<NoOp>();
    ops[vi] = std::make_unique<NoOp>();
    ops[j] = std::move(f);
    ++fused.gqa_kv;
  }
  for (size_t i = 0; i + 1 < ops.size(); ++i) {
    // squeeze-excite -> direct 1x1 conv (one image, FP32 weights)
    SeView se;
    if (se_view(*ops[i], se)) {
      auto* b = dynamic_cast<ConvOp*>(ops[i + 1].get());
      const uint32_t mid = p.kernels[first + i].outputs[0];
      if (!b || b->depthwise || b->bf16 || b->winograd || b->x.b != mid || !private_mid(mid)) continue;
      const ConvDesc& d = b->d;
      if (d.n != 1 || !conv_direct_1x1(d) || d.groups != 1 || d.cin != se.x->c || se.x->n != 1 || se.x->sc < d.h * d.w || may_alias(se.x->b, b->y.b))
        continue;
      auto f = std::make_unique<SePwOp>();
      f->se_op = std::move(ops[i]);
      f->se = se;
      f->pw.reset(static_cast<ConvOp*>(ops[i + 1].release()));
      ops[i] = std::make_unique<NoOp>();
      // The depthwise conv just before, writing the SE input, joins: it pools in its epilogue.
      auto* dw = i > 0 ? dynamic_cast<ConvOp*>(ops[i - 1].get()) : nullptr;
      if (dw && dw->depthwise && dw->y.b == se.x->b && dw->d.n == 1 && dw->d.oh * dw->d.ow == se.x->h * se.x->w) {
        f->dw.reset(static_cast<ConvOp*>(ops[i - 1].release()));
        ops[i - 1] = std::make_unique<NoOp>();
        ++fused.dw_se_pw;
      }
      ops[i + 1] = std::move(f);
      ++fused.se_pw;
      ++i;
      continue;
    }
    auto* a = dynamic_cast<ConvOp*>(ops[i].get());
    auto* b = dynamic_cast<ConvOp*>(ops[i + 1].get());
    if (!a || !b || a->depthwise || a->bf16 || a->winograd || !b->depthwise) continue;
    const ConvDesc& d = a->d;
    const uint32_t mid = p.kernels[first + i].outputs[0];
    // The producer: a direct 1x1 conv, or a dense conv the GEMM conv runs by rows (the stem).
    const bool dense = pw_dw_dense(d);
    if (d.groups != 1 || (dense && !conv_rowmode(d, t.conv_nt) && !conv_rowmode_s2(d, t.conv_nt))) continue;
    ConvOp* c = i + 2 < ops.size() ? dynamic_cast<ConvOp*>(ops[i + 2].get()) : nullptr;
    // A project conv whose residual is the producer's output (MobileNetV3's first block, dw -> pw +
    // identity after the stem) reads it from the band's scratch rows, so that output need not be
    // written either: the stride-1 depthwise keeps the size, and no one else reads it.
    const bool res_mid = c && c->res.valid && c->res.b == mid && readers[mid] == 2 && p.bindings[mid].view_of < 0 &&
                         !has_views[mid] && b->d.sh == 1 && b->d.sw == 1 && b->d.oh == d.oh && b->d.ow == d.ow;
    if (d.has_res || d.has_blend || b->x.b != mid || !(private_mid(mid) || res_mid)) continue;
    // (the 1x1 output is never written: its channel stride, padded or not, does not matter)
    if (b->d.dh != 1 || b->d.dw != 1 || b->d.kh != b->d.kw || b->d.sh != b->d.sw) continue;
    if (may_alias(a->x.b, b->y.b)) continue;  // the banded op reads the 1x1 input while writing
    // Not onto narrow depthwise planes, whose path copies each band's rows once more, per channel:
    // the s2 blocks at 48x156 -> 24x78 (240 ch) and 24x78 -> 12x39 (672 ch), FP32 2 threads, two
    // alternating profiles fused / unfused: 1.40, 1.61 / 1.16, 1.53 ms and 2.34, 2.67 / 1.64, 2.02.
    if (b->d.ow <= kDwNarrowMax) continue;
    // The project 1x1 conv joins where it reads only the depthwise output and the whole band fits the
    // scratch (every channel: the project's reduction runs over all of them).
    const uint32_t dwo = p.kernels[first + i + 1].outputs[0];
    const int64_t win = pw_dw_window_floats(t.conv_nt, t.vec, d);
    const bool project = c && !c->depthwise && !c->bf16 && !c->winograd && conv_direct_1x1(c->d) && c->d.groups == 1 && c->x.b == dwo && private_mid(dwo) && !b->d.has_res && !b->d.has_blend &&
                         !may_alias(a->x.b, c->y.b) && pw_dw_geometry(t.conv_mr, d, b->d, true, win).fits;
    if (res_mid && !project) continue;  // the producer's output must be written for the residual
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
      ++(dense ? fused.conv_dw_pw : fused.pw_dw_pw);
    }
    f->scratch = pw_dw_scratch_floats(t, f->pw->d, f->dw->d, project);
    f->res_mid = res_mid;
    ops[i + 1] = std::move(f);
    ++(dense ? fused.conv_dw : fused.pw_dw);
    ++i;
  }
  return fused;
}

}  // namespace vilrt::cpu
