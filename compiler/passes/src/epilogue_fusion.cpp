// Conv -> FusedConv, then activation, gate blend and residual Add folded into the conv's epilogue;
// x * Sigmoid(x) (either operand order) becomes one SiLU(x) first, so it folds like any activation.
// Epilogue order (FusedConv semantics): v = act(conv + bias); v = v*A + (1-v)*B; v += R.
#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::Node;
using ir::OpType;
using namespace detail;

namespace {

bool has_epilogue_slot(const Node& c, size_t slot) { return c.inputs.size() > slot && !c.inputs[slot].empty(); }

// The Sigmoid node of Mul(x, Sigmoid(x)) / Mul(Sigmoid(x), x) when only that Mul reads it, else -1.
int64_t silu_sigmoid(const ir::Graph& g, const Index& ix, const Node& mul) {
  if (mul.op != OpType::Mul || mul.inputs.size() != 2) return -1;
  for (size_t s = 0; s < 2; ++s) {
    const std::string& sg = mul.inputs[s];
    const int64_t si = ix.prod_index(sg);
    if (si < 0 || !ix.single_use(sg)) continue;
    const Node& sig = g.nodes[size_t(si)];
    if (sig.op == OpType::Sigmoid && sig.inputs[0] == mul.inputs[1 - s]) return si;
  }
  return -1;
}

}  // namespace

int fuse_conv_epilogue(ir::Graph& g, PassContext& ctx) {
  int n = 0;
  for (auto& nd : g.nodes)
    if (nd.op == OpType::Conv) nd.op = OpType::FusedConv;
  return n + fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::set<size_t> touched;
    int k = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      Node& nd = gr.nodes[i];
      if (touched.count(i)) continue;
      // x * sigmoid(x) -> SiLU(x); the conv fold below takes it in the next round
      if (const int64_t si = silu_sigmoid(gr, ix, nd); si >= 0 && !touched.count(size_t(si))) {
        const Node& sig = gr.nodes[size_t(si)];
        ctx.note(fmt::format("Mul '{}' * Sigmoid '{}' -> SiLU", nd.name, sig.name));
        ctx.absorb(nd.name, sig.name);
        nd.op = OpType::SiLU;
        nd.inputs = {sig.inputs[0]};
        nd.attrs.clear();
        touched.insert(i);
        touched.insert(size_t(si));
        ++k;
        continue;
      }
      // activation after a conv with an empty epilogue
      if (const auto act = ir::activation_of(nd)) {
        const std::string& x = nd.inputs[0];
        const int64_t ci = ix.prod_index(x);
        if (ci < 0 || touched.count(size_t(ci)) || !ix.single_use(x)) continue;
        Node& c = gr.nodes[size_t(ci)];
        if (c.op != OpType::FusedConv || ir::attr_string(c, "activation") != ir::activation_name(ir::Activation::None) || has_epilogue_slot(c, 3) ||
            has_epilogue_slot(c, 4))
          continue;
        c.attrs["activation"] = std::string(ir::activation_name(*act));
        if (*act == ir::Activation::HardSigmoid) {
          c.attrs["alpha"] = ir::attr_float(nd, "alpha");
          c.attrs["beta"] = ir::attr_float(nd, "beta");
        }
        c.outputs[0] = nd.outputs[0];
        nd.outputs[0] = nd.outputs[0] + "#fused";  // the old node is now unread; sweep drops it
        ctx.note(fmt::format("{} '{}' fused into conv '{}'", ir::op_name(nd.op), nd.name, c.name));
        ctx.absorb(c.name, nd.name);
        touched.insert(i);
        touched.insert(size_t(ci));
        ++k;
        continue;
      }
      // gate blend whose gate the conv produces
      if (nd.op == OpType::GateBlend) {
        const std::string& s = nd.inputs[0];
        const int64_t ci = ix.prod_index(s);
        if (ci < 0 || touched.count(size_t(ci)) || !ix.single_use(s)) continue;
        Node& c = gr.nodes[size_t(ci)];
        const Shape& os = gr.shape_of(s);
        if (c.op != OpType::FusedConv || has_epilogue_slot(c, 3) || has_epilogue_slot(c, 4) ||
            gr.shape_of(nd.inputs[1]) != os || gr.shape_of(nd.inputs[2]) != os)
          continue;
        c.inputs.resize(6);
        c.inputs[4] = nd.inputs[1];
        c.inputs[5] = nd.inputs[2];
        c.outputs[0] = nd.outputs[0];
        nd.outputs[0] = nd.outputs[0] + "#fused";
        nd.inputs = {s, s, s};
        ctx.note(fmt::format("GateBlend '{}' fused into conv '{}'", nd.name, c.name));
        ctx.absorb(c.name, nd.name);
        touched.insert(i);
        touched.insert(size_t(ci));
        ++k;
        continue;
      }
      // residual Add: the operand a conv produces (the later one) absorbs the other
      if (nd.op == OpType::Add) {
        if (gr.shape_of(nd.inputs[0]) != gr.shape_of(nd.inputs[1]) || nd.inputs[0] == nd.inputs[1]) continue;
        int best = -1;
        int64_t best_at = -1;
        for (int s = 0; s < 2; ++s) {
          const std::string& t = nd.inputs[size_t(s)];
          const int64_t ci = ix.prod_index(t);
          if (ci < 0 || touched.count(size_t(ci)) || !ix.single_use(t)) continue;
          const Node& c = gr.nodes[size_t(ci)];
          if (c.op != OpType::FusedConv || has_epilogue_slot(c, 3)) continue;
          if (ci > best_at) { best = s; best_at = ci; }
        }
        if (best < 0) continue;
        Node& c = gr.nodes[size_t(best_at)];
        const std::string r = nd.inputs[size_t(1 - best)];
        c.inputs.resize(std::max<size_t>(c.inputs.size(), 4));
        c.inputs[3] = r;
        c.outputs[0] = nd.outputs[0];
        nd.outputs[0] = nd.outputs[0] + "#fused";
        nd.inputs = {r, r};
        ctx.note(fmt::format("residual Add '{}' fused into conv '{}'", nd.name, c.name));
        ctx.absorb(c.name, nd.name);
        touched.insert(i);
        touched.insert(size_t(best_at));
        ++k;
      }
    }
    return k;
  });
}

}  // namespace vilrt::compiler
