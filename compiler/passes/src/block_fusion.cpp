// LiteViLNet block patterns -> dedicated ops: SqueezeExcite, Eca, CoordAttention,
// GlobalQueryAttention, GateBlend. Each rewrites the pattern's last node in place (keeping its
// output name) and lets sweep() drop the now unread intermediates.
#include <cmath>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

bool is_1x1_conv(const ir::Graph& g, const Node* c, bool need_bias) {
  if (!c || c->op != OpType::Conv || !g.is_weight(c->inputs[1])) return false;
  if (need_bias && !(c->has_input(2) && g.is_weight(c->inputs[2]))) return false;
  const Shape& w = g.shape_of(c->inputs[1]);
  if (w.size() != 4 || w[2] != 1 || w[3] != 1 || c->attr_int("group", 1) != 1) return false;
  for (int64_t s : c->attr_ints("strides")) if (s != 1) return false;
  for (int64_t p : c->attr_ints("pads")) if (p) return false;
  return true;
}

// GlobalAveragePool(x) or ReduceMean(x, axes {2,3}, keepdims): returns x or "".
std::string gap_input(const ir::Graph& g, const Node* n) {
  if (!n) return {};
  if (n->op == OpType::GlobalAveragePool && g.shape_of(n->inputs[0]).size() == 4) return n->inputs[0];
  if (n->op == OpType::ReduceMean && n->attr_int("keepdims", 1) == 1 && g.shape_of(n->inputs[0]).size() == 4) {
    auto axes = n->attr_ints("axes");
    for (auto& a : axes) if (a < 0) a += 4;
    std::sort(axes.begin(), axes.end());
    if (axes == std::vector<int64_t>{2, 3}) return n->inputs[0];
  }
  return {};
}

std::vector<std::string> names_of(const Index& ix, const std::vector<std::string>& tensors) {
  std::vector<std::string> r;
  for (const auto& t : tensors)
    if (const Node* n = ix.prod(t)) r.push_back(n->name);
  return r;
}

void absorb_all(PassContext& ctx, const std::string& keeper, const std::vector<std::string>& names) {
  for (const auto& n : names) ctx.absorb(keeper, n);
}

// Replaces node `root` with `op` (inputs, attrs), named after the pattern's nodes.
void rewrite(ir::Graph& g, PassContext& ctx, size_t root, OpType op, std::vector<std::string> inputs, ir::Attrs attrs,
             const std::vector<std::string>& pattern_nodes, bool keep_root_name = false) {
  Node& nd = g.nodes[root];
  std::string name = keep_root_name ? nd.name : common_prefix(pattern_nodes);
  if (name != nd.name) name = fresh_node_name(g, name);
  const std::string old = nd.name;
  nd.op = op;
  nd.inputs = std::move(inputs);
  nd.attrs = std::move(attrs);
  nd.name = name;
  ctx.absorb(name, old);
  absorb_all(ctx, name, pattern_nodes);
}

}  // namespace

int fuse_squeeze_excite(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const Node& nd = gr.nodes[i];
      if (nd.op != OpType::Mul) continue;
      for (int s = 0; s < 2; ++s) {
        const std::string& st = nd.inputs[size_t(s)];
        const std::string& x = nd.inputs[size_t(1 - s)];
        const Node* gate = ix.prod(st);
        if (!gate || !ix.single_use(st) || (gate->op != OpType::HardSigmoid && gate->op != OpType::Sigmoid)) continue;
        const Node* fc2 = ix.prod(gate->inputs[0]);
        if (!is_1x1_conv(gr, fc2, true) || !ix.single_use(gate->inputs[0])) continue;
        const Node* act = ix.prod(fc2->inputs[0]);
        if (!act || !ix.single_use(fc2->inputs[0]) || (act->op != OpType::Relu && act->op != OpType::HardSwish)) continue;
        const Node* fc1 = ix.prod(act->inputs[0]);
        if (!is_1x1_conv(gr, fc1, true) || !ix.single_use(act->inputs[0])) continue;
        const Node* pool = ix.prod(fc1->inputs[0]);
        if (gap_input(gr, pool) != x || !ix.single_use(fc1->inputs[0])) continue;
        if (gr.shape_of(st) != Shape{gr.shape_of(x)[0], gr.shape_of(x)[1], 1, 1}) continue;
        ir::Attrs a{{"activation", std::string(act->op == OpType::Relu ? "relu" : "hardswish")},
                    {"gate", std::string(gate->op == OpType::HardSigmoid ? "hardsigmoid" : "sigmoid")}};
        if (gate->op == OpType::HardSigmoid) {
          a["alpha"] = ir::attr_float(*gate, "alpha");
          a["beta"] = ir::attr_float(*gate, "beta");
        }
        const auto pattern = names_of(ix, {fc1->inputs[0], act->inputs[0], fc2->inputs[0], gate->inputs[0], st, nd.outputs[0]});
        std::vector<std::string> ins{x, fc1->inputs[1], fc1->inputs[2], fc2->inputs[1], fc2->inputs[2]};
        rewrite(gr, ctx, i, OpType::SqueezeExcite, ins, a, pattern);
        ctx.note(fmt::format("squeeze-excitation -> SqueezeExcite '{}'", gr.nodes[i].name));
        ++n;
        break;
      }
    }
    return n;
  });
}

int fuse_eca(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const Node& nd = gr.nodes[i];
      if (nd.op != OpType::Mul) continue;
      for (int s = 0; s < 2; ++s) {
        const std::string& st = nd.inputs[size_t(s)];
        const std::string& x = nd.inputs[size_t(1 - s)];
        if (!ix.single_use(st) || gr.shape_of(x).size() != 4) continue;
        const Shape& xs = gr.shape_of(x);
        if (gr.shape_of(st) != Shape{xs[0], xs[1], 1, 1}) continue;
        const std::string sg = through_reshapes(ix, st);
        const Node* sig = ix.prod(sg, OpType::Sigmoid);
        if (!sig || !(sg == st || ix.single_use(sg))) continue;
        const Node* conv = ix.prod(sig->inputs[0], OpType::Conv);
        if (!conv || !ix.single_use(sig->inputs[0]) || !gr.is_weight(conv->inputs[1]) || conv->has_input(2)) continue;
        const Shape& w = gr.shape_of(conv->inputs[1]);
        if (w.size() != 3 || w[0] != 1 || w[1] != 1) continue;
        const auto pads = conv->attr_ints("pads", {0, 0});
        const auto strides = conv->attr_ints("strides", {1});
        const auto dil = conv->attr_ints("dilations", {1});
        if (pads.size() != 2 || pads[0] != pads[1] || 2 * pads[0] != w[2] - 1 || strides[0] != 1 || dil[0] != 1) continue;
        const Shape& cin = gr.shape_of(conv->inputs[0]);
        if (cin != Shape{xs[0], 1, xs[1]} || !ix.single_use(conv->inputs[0])) continue;
        const std::string pooled = through_reshapes(ix, conv->inputs[0]);
        if (pooled == conv->inputs[0] || !ix.single_use(pooled)) continue;
        if (gap_input(gr, ix.prod(pooled)) != x) continue;
        const auto pattern = names_of(ix, {pooled, conv->inputs[0], sig->inputs[0], sg, st, nd.outputs[0]});
        rewrite(gr, ctx, i, OpType::Eca, {x, conv->inputs[1]}, {{"pad", pads[0]}}, pattern);
        ctx.note(fmt::format("efficient channel attention -> Eca '{}' (k={})", gr.nodes[i].name, w[2]));
        ++n;
        break;
      }
    }
    return n;
  });
}

namespace {

struct CaBranch {  // sigmoid(conv(y_part)) with its pieces
  const Node* conv = nullptr;
  std::string slice_src;  // tensor sliced (the shared hidden tensor)
  int64_t start = 0, count = 0;
};

// sigmoid(Conv1x1(Reshape?(Slice(y, axis 2)))) -> branch, or false.
bool ca_branch(const ir::Graph& g, const Index& ix, const std::string& t, CaBranch* b) {
  const Node* sig = ix.prod(t, OpType::Sigmoid);
  if (!sig || !ix.single_use(t)) return false;
  const Node* conv = ix.prod(sig->inputs[0]);
  if (!is_1x1_conv(g, conv, true) || !ix.single_use(sig->inputs[0])) return false;
  const std::string sl = through_reshapes(ix, conv->inputs[0]);
  if (sl != conv->inputs[0] && !ix.single_use(conv->inputs[0])) return false;
  const Node* slice = ix.prod(sl, OpType::Slice);
  if (!slice || !ix.single_use(sl)) return false;
  const Shape& ys = g.shape_of(slice->inputs[0]);
  if (ys.size() != 4 || ys[3] != 1) return false;
  const auto dims = ir::slice_dims(*slice, ys);
  for (size_t d = 0; d < 4; ++d)
    if (d != 2 && (dims[d].start != 0 || dims[d].count != ys[d] || dims[d].step != 1)) return false;
  if (dims[2].step != 1) return false;
  b->conv = conv;
  b->slice_src = slice->inputs[0];
  b->start = dims[2].start;
  b->count = dims[2].count;
  return true;
}

}  // namespace

int fuse_coord_attention(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const Node& outer = gr.nodes[i];
      if (outer.op != OpType::Mul) continue;
      // outer = Mul(Mul(x, a1), a2) in any operand order
      for (int s = 0; s < 2; ++s) {
        const std::string& m1t = outer.inputs[size_t(s)];
        const std::string& a2 = outer.inputs[size_t(1 - s)];
        const Node* inner = ix.prod(m1t, OpType::Mul);
        if (!inner || !ix.single_use(m1t)) continue;
        bool matched = false;
        for (int u = 0; u < 2 && !matched; ++u) {
          const std::string& x = inner->inputs[size_t(u)];
          const std::string& a1 = inner->inputs[size_t(1 - u)];
          const Shape& xs = gr.shape_of(x);
          if (xs.size() != 4) continue;
          const int64_t B = xs[0], C = xs[1], H = xs[2], W = xs[3];
          std::string ah_t, aw_t;
          if (gr.shape_of(a1) == Shape{B, C, H, 1} && gr.shape_of(a2) == Shape{B, C, 1, W}) { ah_t = a1; aw_t = a2; }
          else if (gr.shape_of(a2) == Shape{B, C, H, 1} && gr.shape_of(a1) == Shape{B, C, 1, W}) { ah_t = a2; aw_t = a1; }
          else continue;
          if (H == 1 || W == 1) continue;  // ambiguous orientation
          CaBranch bh, bw;
          if (!ca_branch(gr, ix, ah_t, &bh) || !ca_branch(gr, ix, aw_t, &bw)) continue;
          if (bh.slice_src != bw.slice_src || bh.start != 0 || bh.count != H || bw.start != H || bw.count != W) continue;
          const std::string& y = bh.slice_src;
          if (ix.uses(y) != 2 || ix.outputs.count(y)) continue;
          const Node* act = ix.prod(y, OpType::HardSwish);
          if (!act) continue;
          const Node* conv1 = ix.prod(act->inputs[0]);
          if (!is_1x1_conv(gr, conv1, true) || !ix.single_use(act->inputs[0])) continue;
          const Node* cat = ix.prod(conv1->inputs[0], OpType::Concat);
          if (!cat || !ix.single_use(conv1->inputs[0]) || cat->inputs.size() != 2) continue;
          int64_t axis = cat->attr_int("axis", 0);
          if (axis < 0) axis += 4;
          if (axis != 2) continue;
          // cat = [mean_W(x) (B,C,H,1); reshape(mean_H(x) (B,C,1,W)) -> (B,C,W,1)]
          const Node* mh = ix.prod(cat->inputs[0], OpType::ReduceMean);
          const std::string xw_src = through_reshapes(ix, cat->inputs[1]);
          const Node* mw = ix.prod(xw_src, OpType::ReduceMean);
          if (!mh || !mw || mh->inputs[0] != x || mw->inputs[0] != x || !ix.single_use(cat->inputs[0])) continue;
          if (xw_src != cat->inputs[1] && !ix.single_use(cat->inputs[1])) continue;
          auto ax = [](const Node* r) { auto a = r->attr_ints("axes"); for (auto& v : a) if (v < 0) v += 4; return a; };
          if (ax(mh) != std::vector<int64_t>{3} || ax(mw) != std::vector<int64_t>{2} || mh->attr_int("keepdims", 1) != 1 ||
              mw->attr_int("keepdims", 1) != 1 || gr.shape_of(cat->inputs[1]) != Shape{B, C, W, 1})
            continue;
          const auto pattern = names_of(ix, {cat->inputs[0], xw_src, cat->inputs[1], conv1->inputs[0], act->inputs[0], y,
                                             bh.conv->inputs[0], bw.conv->inputs[0], bh.conv->outputs[0], bw.conv->outputs[0],
                                             ah_t, aw_t, m1t, outer.outputs[0]});
          std::vector<std::string> ins{x, conv1->inputs[1], conv1->inputs[2], bh.conv->inputs[1], bh.conv->inputs[2],
                                       bw.conv->inputs[1], bw.conv->inputs[2]};
          rewrite(gr, ctx, i, OpType::CoordAttention, ins, {{"activation", std::string("hardswish")}}, pattern);
          ctx.note(fmt::format("coordinate attention -> CoordAttention '{}'", gr.nodes[i].name));
          ++n;
          matched = true;
        }
        if (matched) break;
      }
    }
    return n;
  });
}

int fuse_global_query_attention(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const Node& ctxm = gr.nodes[i];
      if (ctxm.op != OpType::MatMul) continue;
      // context = MatMul(V [B,d,N], alpha^T [B,N,1])
      const std::string& v3 = ctxm.inputs[0];
      const Shape& vs = gr.shape_of(v3);
      if (vs.size() != 3) continue;
      const int64_t B = vs[0], D = vs[1], N = vs[2];
      const std::string& at = ctxm.inputs[1];
      if (gr.shape_of(at) != Shape{B, N, 1} || !ix.single_use(at)) continue;
      const std::string al = through_reshapes(ix, at);
      const Node* sm = ix.prod(al, OpType::Softmax);
      if (!sm || !ix.single_use(al) || al == at) continue;
      const Shape& ss = gr.shape_of(al);
      int64_t axis = sm->attr_int("axis", -1);
      if (axis < 0) axis += int64_t(ss.size());
      if (ss != Shape{B, 1, N} || axis != 2) continue;
      const Node* sc = ix.prod(sm->inputs[0], OpType::MatMul);
      if (!sc || !ix.single_use(sm->inputs[0])) continue;
      const std::string& q3 = sc->inputs[0];
      const std::string& k3 = sc->inputs[1];
      if (gr.shape_of(q3) != Shape{B, 1, D} || gr.shape_of(k3) != Shape{B, D, N}) continue;
      // K and V straight from their producers when the reshape only flattens trailing dims
      auto source = [&](const std::string& t) {
        const std::string u = through_reshapes(ix, t);
        const Shape& us = gr.shape_of(u);
        if (u != t && us.size() >= 3 && us[0] == B && us[1] == D && numel(us) == B * D * N && ix.single_use(t)) return u;
        return t;
      };
      const std::string k = source(k3), v = source(v3);
      if (gr.shape_of(k) != gr.shape_of(v)) continue;
      // query: drop reshapes and fold a scalar scale
      std::string q = through_reshapes(ix, q3);
      if (q != q3 && !ix.single_use(q3)) q = q3;
      float scale = 1.f;
      if (const Node* mul = ix.prod(q, OpType::Mul); mul && ix.single_use(q) && numel(gr.shape_of(q)) == B * D) {
        float c;
        if (scalar_weight(gr, mul->inputs[1], &c) && gr.shape_of(mul->inputs[0]) == gr.shape_of(q)) { scale = c; q = mul->inputs[0]; }
        else if (scalar_weight(gr, mul->inputs[0], &c) && gr.shape_of(mul->inputs[1]) == gr.shape_of(q)) { scale = c; q = mul->inputs[1]; }
      }
      const auto pattern = names_of(ix, {q3, sc->outputs[0], al, at, ctxm.outputs[0]});
      rewrite(gr, ctx, i, OpType::GlobalQueryAttention, {q, k, v}, {{"scale", scale}}, pattern);
      ctx.note(fmt::format("one-query attention over {} positions -> GlobalQueryAttention '{}' (scale {:g})", N,
                           gr.nodes[i].name, scale));
      ++n;
    }
    return n;
  });
}

int fuse_gate_blend(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const Node& add = gr.nodes[i];
      if (add.op != OpType::Add) continue;
      const Node* m1 = ix.prod(add.inputs[0], OpType::Mul);
      const Node* m2 = ix.prod(add.inputs[1], OpType::Mul);
      if (!m1 || !m2 || !ix.single_use(add.inputs[0]) || !ix.single_use(add.inputs[1])) continue;
      bool done = false;
      // one Mul is s*a, the other (1 - s)*b
      for (int swap = 0; swap < 2 && !done; ++swap) {
        const Node* ma = swap ? m2 : m1;
        const Node* mb = swap ? m1 : m2;
        for (int u = 0; u < 2 && !done; ++u) {
          const std::string& inv = mb->inputs[size_t(u)];
          const std::string& b = mb->inputs[size_t(1 - u)];
          const Node* sub = ix.prod(inv, OpType::Sub);
          float one;
          if (!sub || !ix.single_use(inv) || !scalar_weight(gr, sub->inputs[0], &one) || one != 1.f) continue;
          const std::string& s = sub->inputs[1];
          std::string a;
          if (ma->inputs[0] == s) a = ma->inputs[1];
          else if (ma->inputs[1] == s) a = ma->inputs[0];
          else continue;
          const auto pattern = names_of(ix, {add.inputs[0], add.inputs[1], inv, add.outputs[0]});
          rewrite(gr, ctx, i, OpType::GateBlend, {s, a, b}, {}, pattern, true);
          ctx.note(fmt::format("s*a + (1-s)*b -> GateBlend '{}'", gr.nodes[i].name));
          ++n;
          done = true;
        }
      }
    }
    return n;
  });
}

}  // namespace vilrt::compiler
