// BatchNorm folding: into the preceding Conv/Gemm, else the following 1x1 Conv, else an affine.
#include <cmath>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

struct Affine {  // BN(x) = x * s + t per channel
  std::vector<double> s, t;
};

Affine bn_affine(const ir::Graph& g, const Node& bn) {
  const auto& gamma = g.weights.at(bn.inputs[1]).data;
  const auto& beta = g.weights.at(bn.inputs[2]).data;
  const auto& mean = g.weights.at(bn.inputs[3]).data;
  const auto& var = g.weights.at(bn.inputs[4]).data;
  const double eps = bn.attr_float("epsilon", 1e-5f);
  Affine a;
  for (size_t c = 0; c < gamma.size(); ++c) {
    const double s = double(gamma[c]) / std::sqrt(double(var[c]) + eps);
    a.s.push_back(s);
    a.t.push_back(double(beta[c]) - double(mean[c]) * s);
  }
  return a;
}

bool bn_params_are_weights(const ir::Graph& g, const Node& bn) {
  for (size_t i = 1; i < 5; ++i)
    if (!g.is_weight(bn.inputs[i])) return false;
  return true;
}

bool plain_conv(const Node& n) {
  if (n.op == OpType::Conv) return true;
  return n.op == OpType::FusedConv && n.inputs.size() <= 3 && n.attr_string("activation", "none") == "none";
}

bool zero_pads(const Node& conv) {
  for (int64_t p : conv.attr_ints("pads")) if (p) return false;
  return true;
}

}  // namespace

int fold_batchnorm(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::vector<bool> dead(gr.nodes.size(), false);
    std::set<size_t> touched;
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      if (gr.nodes[i].op != OpType::BatchNorm || touched.count(i) || !bn_params_are_weights(gr, gr.nodes[i])) continue;
      const Node bn = gr.nodes[i];
      const Affine a = bn_affine(gr, bn);
      const int64_t C = int64_t(a.s.size());
      const std::string& x = bn.inputs[0];
      const int64_t pi = ix.prod_index(x);
      Node* p = pi >= 0 ? &gr.nodes[size_t(pi)] : nullptr;
      // 1. into the preceding Conv
      if (p && plain_conv(*p) && ix.single_use(x) && gr.is_weight(p->inputs[1]) && !touched.count(size_t(pi)) &&
          (!p->has_input(2) || gr.is_weight(p->inputs[2]))) {
        const Tensor& w = gr.weights.at(p->inputs[1]);
        Tensor nw = w, nb(Shape{C}, 0.f);
        const int64_t per = w.size() / C;
        for (int64_t m = 0; m < C; ++m) {
          for (int64_t k = 0; k < per; ++k) nw.data[size_t(m * per + k)] = float(double(w.data[size_t(m * per + k)]) * a.s[size_t(m)]);
          const double b0 = p->has_input(2) ? gr.weights.at(p->inputs[2]).data[size_t(m)] : 0.0;
          nb.data[size_t(m)] = float(b0 * a.s[size_t(m)] + a.t[size_t(m)]);
        }
        const std::string wn = gr.add_weight(fresh_weight(gr, p->name + ".weight.bn"), std::move(nw));
        const std::string bname = gr.add_weight(fresh_weight(gr, p->name + ".bias.bn"), std::move(nb));
        p->inputs.resize(std::max<size_t>(p->inputs.size(), 3));
        p->inputs[1] = wn;
        p->inputs[2] = bname;
        p->outputs[0] = bn.outputs[0];
        ctx.note(fmt::format("folded BatchNorm '{}' into Conv '{}'", bn.name, p->name));
        ctx.absorb(p->name, bn.name);
        dead[i] = true;
        touched.insert(size_t(pi));
        ++n;
        continue;
      }
      // 2. into the preceding Gemm (2-D, channels = columns)
      if (p && p->op == OpType::Gemm && ix.single_use(x) && gr.shape_of(x).size() == 2 && gr.is_weight(p->inputs[1]) &&
          !touched.count(size_t(pi)) && (!p->has_input(2) || gr.is_weight(p->inputs[2]))) {
        const Shape cs = p->has_input(2) ? gr.shape_of(p->inputs[2]) : Shape{};
        const bool c_ok = !p->has_input(2) || cs == Shape{C} || cs == Shape{1, C};
        if (c_ok) {
          const bool tb = p->attr_int("transB", 0) != 0;
          const double beta = p->attr_float("beta", 1.f);
          const Tensor& w = gr.weights.at(p->inputs[1]);
          Tensor nw = w, nb(Shape{C}, 0.f);
          const int64_t K = w.size() / C;
          for (int64_t nn = 0; nn < C; ++nn)
            for (int64_t k = 0; k < K; ++k) {
              const size_t at = size_t(tb ? nn * K + k : k * C + nn);
              nw.data[at] = float(double(w.data[at]) * a.s[size_t(nn)]);
            }
          for (int64_t nn = 0; nn < C; ++nn) {
            const double c0 = p->has_input(2) ? beta * gr.weights.at(p->inputs[2]).data[size_t(nn)] : 0.0;
            nb.data[size_t(nn)] = float(c0 * a.s[size_t(nn)] + a.t[size_t(nn)]);
          }
          p->inputs.resize(3);
          p->inputs[1] = gr.add_weight(fresh_weight(gr, p->name + ".weight.bn"), std::move(nw));
          p->inputs[2] = gr.add_weight(fresh_weight(gr, p->name + ".bias.bn"), std::move(nb));
          p->attrs["beta"] = 1.f;
          p->outputs[0] = bn.outputs[0];
          ctx.note(fmt::format("folded BatchNorm '{}' into Gemm '{}'", bn.name, p->name));
          ctx.absorb(p->name, bn.name);
          dead[i] = true;
          touched.insert(size_t(pi));
          ++n;
          continue;
        }
      }
      // 3. into a following 1x1 unpadded Conv (exact: no padding sees the shift)
      const std::string& y = bn.outputs[0];
      if (ix.single_use(y)) {
        const size_t ci = ix.consumers.at(y)[0];
        Node& c = gr.nodes[ci];
        if (plain_conv(c) && c.inputs[0] == y && gr.is_weight(c.inputs[1]) && !touched.count(ci) &&
            (!c.has_input(2) || gr.is_weight(c.inputs[2])) && zero_pads(c) && gr.shape_of(c.inputs[1]).size() == 4 &&
            gr.shape_of(c.inputs[1])[2] == 1 && gr.shape_of(c.inputs[1])[3] == 1) {
          const Tensor& w = gr.weights.at(c.inputs[1]);
          const int64_t M = w.dim(0), Cg = w.dim(1), group = c.attr_int("group", 1), Mg = M / group;
          Tensor nw = w, nb(Shape{M}, 0.f);
          for (int64_t m = 0; m < M; ++m) {
            double acc = c.has_input(2) ? gr.weights.at(c.inputs[2]).data[size_t(m)] : 0.0;
            for (int64_t k = 0; k < Cg; ++k) {
              const int64_t ic = (m / Mg) * Cg + k;
              const size_t at = size_t(m * Cg + k);
              nw.data[at] = float(double(w.data[at]) * a.s[size_t(ic)]);
              acc += double(w.data[at]) * a.t[size_t(ic)];
            }
            nb.data[size_t(m)] = float(acc);
          }
          c.inputs.resize(std::max<size_t>(c.inputs.size(), 3));
          c.inputs[0] = x;
          c.inputs[1] = gr.add_weight(fresh_weight(gr, c.name + ".weight.bn"), std::move(nw));
          c.inputs[2] = gr.add_weight(fresh_weight(gr, c.name + ".bias.bn"), std::move(nb));
          ctx.note(fmt::format("folded BatchNorm '{}' into the following 1x1 Conv '{}'", bn.name, c.name));
          ctx.absorb(c.name, bn.name);
          dead[i] = true;
          touched.insert(ci);
          ++n;
          continue;
        }
      }
      // 4. standalone rank-4 BN: per-channel affine as a depthwise 1x1 conv
      if (gr.shape_of(x).size() == 4) {
        Tensor w(Shape{C, 1, 1, 1}), b(Shape{C});
        for (int64_t c = 0; c < C; ++c) {
          w.data[size_t(c)] = float(a.s[size_t(c)]);
          b.data[size_t(c)] = float(a.t[size_t(c)]);
        }
        Node& nd = gr.nodes[i];
        const std::string wn = gr.add_weight(fresh_weight(gr, bn.name + ".scale"), std::move(w));
        const std::string bname = gr.add_weight(fresh_weight(gr, bn.name + ".shift"), std::move(b));
        nd.op = OpType::Conv;
        nd.inputs = {x, wn, bname};
        nd.attrs = {{"group", C}};
        ctx.note(fmt::format("BatchNorm '{}' has no conv to fold into: now a per-channel affine (depthwise 1x1 Conv)", bn.name));
        touched.insert(i);
        ++n;
      }
    }
    compact(gr, dead);
    return n;
  });
}

}  // namespace vilrt::compiler
