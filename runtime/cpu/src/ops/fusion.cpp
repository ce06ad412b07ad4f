// Backend-level fusion of a 1x1 conv feeding a depthwise conv into one banded op (ops.h fuse_ops).
#include "conv.h"

namespace vilrt::cpu {
namespace {

class NoOp final : public Op {
 public:
  void run(const RunEnv&) const override {}
  const char* impl() const override { return "fused"; }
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
  const char* impl() const override { return "pw_dw"; }
};

}  // namespace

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
    // Worth it only where the intermediate is large (memory-bound): LiteViLNet 384x1248 FP32, fused
    // against unfused per block, 2 threads: 72-ch s1 at 96x312 (8.6 MB) 1.62 against 2.08 ms, 672-ch
    // s2 at 24x78 (5 MB) 1.44 against 1.69; the 120- and 672-ch s1 blocks at 48x156 and 24x78
    // (3.6-5 MB) ran 1-20 % slower fused (the per-band depthwise calls cost more than the traffic saved).
    const uint64_t mid_bytes = p.bindings[mid].extent;
    if (mid_bytes < (b->d.sh == 2 ? (4u << 20) : (6u << 20))) continue;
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

}  // namespace vilrt::cpu
