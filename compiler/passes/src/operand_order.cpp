// Sub / Div with a constant first operand that no fusion took (`6 - x`; the gate's `1 - s` is the
// gate-blend's): the plan's element-wise kernels read a binding as operand 0.
//   Sub(c, x) -> Add(Mul(x, -1), c)   (exact: negation is exact, then one rounding as before)
//   Div(c, x) -> refused, naming the node (no element-wise code divides a constant by a binding;
//                `1 / x` before a Mul is equivalent-forms' `x * Div(1, y)` -> `Div(x, y)`)
// Thread-safety: none (mutates the graph). Failure: Unsupported for Div(c, x).
#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::OpType;
using namespace detail;

int reorder_constant_operands(ir::Graph& g, PassContext& ctx) {
  int n = 0;
  std::vector<ir::Node> added;
  for (auto& nd : g.nodes) {
    if ((nd.op != OpType::Sub && nd.op != OpType::Div) || nd.inputs.size() != 2 || !g.is_weight(nd.inputs[0]) ||
        g.is_weight(nd.inputs[1]))
      continue;
    if (nd.op == OpType::Div)
      fail(ErrorCategory::Unsupported,
           "node '{}' (Div): a constant dividend '{}' divided by a computed tensor '{}' is not supported (the plan's "
           "element-wise kernels take the computed operand first); write it as a product with the divisor's "
           "reciprocal computed upstream, or keep it inside a form the compiler fuses",
           nd.name, nd.inputs[0], nd.inputs[1]);
    const std::string c = nd.inputs[0], x = nd.inputs[1];
    const std::string m1 = fresh_weight(g, nd.name + "/minus_one");
    g.add_weight(m1, Tensor(Shape{}, std::vector<float>{-1.f}));
    ir::Node neg;
    neg.op = OpType::Mul;
    neg.name = fresh_node_name(g, nd.name + "/neg");
    neg.inputs = {x, m1};
    neg.outputs = {nd.name + "/neg_out"};
    for (int k = 1; g.values.count(neg.outputs[0]) || g.is_weight(neg.outputs[0]); ++k)
      neg.outputs[0] = nd.name + "/neg_out_" + std::to_string(k);
    nd.op = OpType::Add;
    nd.inputs = {neg.outputs[0], c};
    ctx.note(fmt::format("Sub '{}' of a constant first: Add(Mul(x, -1), c)", nd.name));
    added.push_back(std::move(neg));
    ++n;
  }
  if (n) {
    g.nodes.insert(g.nodes.end(), added.begin(), added.end());
    ir::topo_sort(g);
    ir::infer_shapes(g);
  }
  return n;
}

}  // namespace vilrt::compiler
