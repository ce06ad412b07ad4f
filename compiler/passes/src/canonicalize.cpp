// Decomposed ops -> their IR op: HardSwish, GELU (erf form), LayerNorm.
#include <cmath>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

// The other operand of a binary node, given one of them; "" if `t` is not an operand.
std::string other(const Node& n, const std::string& t) {
  if (n.inputs[0] == t) return n.inputs[1];
  if (n.inputs[1] == t) return n.inputs[0];
  return {};
}

bool is_scalar(const ir::Graph& g, const std::string& t, float v, float tol = 1e-4f) {
  float x;
  return scalar_weight(g, t, &x) && near(x, v, tol);
}

// Factors of a product tree of single-use Mul nodes rooted at `t` (the root itself may be shared).
void factors(const Index& ix, const std::string& t, bool root, std::vector<std::string>& out, int depth = 0) {
  const Node* m = ix.prod(t, OpType::Mul);
  if (m && depth < 3 && (root || ix.single_use(t))) {
    factors(ix, m->inputs[0], false, out, depth + 1);
    factors(ix, m->inputs[1], false, out, depth + 1);
  } else {
    out.push_back(t);
  }
}

// x / sqrt(2) or x * (1/sqrt(2)): returns x or "".
std::string erf_argument(const ir::Graph& g, const Index& ix, const std::string& t) {
  const Node* d = ix.prod(t);
  if (!d || !ix.single_use(t)) return {};
  if (d->op == OpType::Div && is_scalar(g, d->inputs[1], float(M_SQRT2))) return d->inputs[0];
  if (d->op == OpType::Mul) {
    if (is_scalar(g, d->inputs[1], float(M_SQRT1_2))) return d->inputs[0];
    if (is_scalar(g, d->inputs[0], float(M_SQRT1_2))) return d->inputs[1];
  }
  return {};
}

// 1 + erf(x / sqrt 2): returns x or "".
std::string one_plus_erf(const ir::Graph& g, const Index& ix, const std::string& t) {
  const Node* a = ix.prod(t, OpType::Add);
  if (!a || !ix.single_use(t)) return {};
  for (int s = 0; s < 2; ++s) {
    if (!is_scalar(g, a->inputs[size_t(1 - s)], 1.f)) continue;
    const Node* e = ix.prod(a->inputs[size_t(s)], OpType::Erf);
    if (!e || !ix.single_use(a->inputs[size_t(s)])) continue;
    return erf_argument(g, ix, e->inputs[0]);
  }
  return {};
}

bool single_last_axis(const Node& rm, size_t rank) {
  const auto axes = rm.attr_ints("axes");
  return rm.attr_int("keepdims", 1) == 1 && axes.size() == 1 && (axes[0] == -1 || axes[0] == int64_t(rank) - 1);
}

// Div(x - mean(x), sqrt(mean((x - mean)^2) + eps)) over the last axis: returns x and eps.
bool layer_norm_core(const ir::Graph& g, const Index& ix, const Node& div, std::string* x, float* eps) {
  const Node* sub = ix.prod(div.inputs[0], OpType::Sub);
  const Node* sq = ix.prod(div.inputs[1], OpType::Sqrt);
  if (!sub || !sq || !ix.single_use(div.inputs[1])) return false;
  const std::string& d = div.inputs[0];
  const Node* mean = ix.prod(sub->inputs[1], OpType::ReduceMean);
  if (!mean || mean->inputs[0] != sub->inputs[0]) return false;
  const size_t rank = g.shape_of(sub->inputs[0]).size();
  if (!single_last_axis(*mean, rank)) return false;
  const Node* add = ix.prod(sq->inputs[0], OpType::Add);
  if (!add || !ix.single_use(sq->inputs[0])) return false;
  std::string var_t;
  if (scalar_weight(g, add->inputs[1], eps)) var_t = add->inputs[0];
  else if (scalar_weight(g, add->inputs[0], eps)) var_t = add->inputs[1];
  else return false;
  const Node* var = ix.prod(var_t, OpType::ReduceMean);
  if (!var || !ix.single_use(var_t) || !single_last_axis(*var, rank)) return false;
  const Node* pw = ix.prod(var->inputs[0]);
  if (!pw || !ix.single_use(var->inputs[0])) return false;
  const bool square = (pw->op == OpType::Pow && pw->inputs[0] == d && is_scalar(g, pw->inputs[1], 2.f, 0.f)) ||
                      (pw->op == OpType::Mul && pw->inputs[0] == d && pw->inputs[1] == d);
  if (!square) return false;
  *x = sub->inputs[0];
  return true;
}

}  // namespace

int canonicalize_ops(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::set<size_t> touched;
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      Node& nd = gr.nodes[i];
      if (touched.count(i)) continue;
      if (nd.op == OpType::Mul) {
        // x * HardSigmoid(x; 1/6, 1/2) -> HardSwish(x)
        bool done = false;
        for (int s = 0; s < 2 && !done; ++s) {
          const std::string& h = nd.inputs[size_t(s)];
          const Node* hs = ix.prod(h, OpType::HardSigmoid);
          if (!hs || !ix.single_use(h) || hs->inputs[0] != nd.inputs[size_t(1 - s)]) continue;
          if (!near(hs->attr_float("alpha", 0.2f), 1.f / 6.f, 1e-5f) || !near(hs->attr_float("beta", 0.5f), 0.5f)) continue;
          ctx.note(fmt::format("'{}' * HardSigmoid '{}' is HardSwish", nd.name, hs->name));
          ctx.absorb(nd.name, hs->name);
          const std::string x = hs->inputs[0];
          nd.op = OpType::HardSwish;
          nd.inputs = {x};
          nd.attrs.clear();
          touched.insert(size_t(ix.prod_index(h)));
          done = true;
          ++n;
        }
        if (done) continue;
        // x * (1 + erf(x / sqrt 2)) * 0.5 in any association -> Gelu(x)
        std::vector<std::string> f;
        factors(ix, nd.outputs[0], true, f);
        if (f.size() == 3) {
          int half = -1;
          for (int k = 0; k < 3; ++k)
            if (is_scalar(gr, f[size_t(k)], 0.5f)) half = k;
          if (half >= 0) {
            std::vector<std::string> rest;
            for (int k = 0; k < 3; ++k)
              if (k != half) rest.push_back(f[size_t(k)]);
            for (int s = 0; s < 2; ++s) {
              const std::string x = one_plus_erf(gr, ix, rest[size_t(s)]);
              if (x.empty() || x != rest[size_t(1 - s)]) continue;
              ctx.note(fmt::format("erf-form GELU ending at '{}' is Gelu", nd.name));
              nd.op = OpType::Gelu;
              nd.inputs = {x};
              nd.attrs.clear();
              ++n;
              break;
            }
          }
        }
        if (nd.op == OpType::Gelu) continue;
        // LayerNorm without scale * gamma -> scale
        for (int s = 0; s < 2; ++s) {
          const std::string& t = nd.inputs[size_t(s)];
          const Node* ln = ix.prod(t, OpType::LayerNorm);
          const std::string& gm = nd.inputs[size_t(1 - s)];
          if (!ln || !ix.single_use(t) || ln->inputs.size() > 1 || !gr.is_weight(gm) || touched.count(size_t(ix.prod_index(t)))) continue;
          const Shape& xs = gr.shape_of(ln->inputs[0]);
          if (gr.shape_of(gm) != Shape{xs.back()}) continue;
          ctx.note(fmt::format("'{}' scales LayerNorm '{}': now its scale", nd.name, ln->name));
          ctx.absorb(nd.name, ln->name);
          Node merged = *ln;
          merged.name = nd.name;
          merged.inputs.push_back(gm);
          merged.outputs = nd.outputs;
          touched.insert(size_t(ix.prod_index(t)));
          nd = merged;
          ++n;
          break;
        }
        continue;
      }
      if (nd.op == OpType::Add) {
        // LayerNorm (bias-free) + beta -> bias
        for (int s = 0; s < 2; ++s) {
          const std::string& t = nd.inputs[size_t(s)];
          const Node* ln = ix.prod(t, OpType::LayerNorm);
          const std::string& bt = nd.inputs[size_t(1 - s)];
          if (!ln || !ix.single_use(t) || ln->inputs.size() > 2 || !gr.is_weight(bt) || touched.count(size_t(ix.prod_index(t)))) continue;
          const Shape& xs = gr.shape_of(ln->inputs[0]);
          if (gr.shape_of(bt) != Shape{xs.back()}) continue;
          ctx.note(fmt::format("'{}' shifts LayerNorm '{}': now its bias", nd.name, ln->name));
          ctx.absorb(nd.name, ln->name);
          Node merged = *ln;
          merged.name = nd.name;
          if (merged.inputs.size() == 1)
            merged.inputs.push_back(gr.add_weight(fresh_weight(gr, nd.name + ".ones"), Tensor(Shape{xs.back()}, 1.f)));
          merged.inputs.push_back(bt);
          merged.outputs = nd.outputs;
          touched.insert(size_t(ix.prod_index(t)));
          nd = merged;
          ++n;
          break;
        }
        continue;
      }
      if (nd.op == OpType::Div) {
        std::string x;
        float eps = 0;
        if (!layer_norm_core(gr, ix, nd, &x, &eps)) continue;
        ctx.note(fmt::format("mean/variance normalisation ending at '{}' is LayerNorm (eps {:g})", nd.name, eps));
        nd.op = OpType::LayerNorm;
        nd.inputs = {x};
        nd.attrs = {{"axis", int64_t(-1)}, {"epsilon", eps}};
        touched.insert(i);
        ++n;
      }
    }
    return n;
  });
}

}  // namespace vilrt::compiler
