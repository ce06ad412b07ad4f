#include <chrono>

#include "graph_util.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

const std::vector<Pass>& default_pipeline() {
  static const std::vector<Pass> p = {
      {"dead-code", "training-only nodes, unread nodes and unused weights", eliminate_dead_code},
      {"noops", "Identity and Dropout", eliminate_noops},
      {"constant-folding", "nodes over constants only", fold_constants},
      {"cse", "duplicate nodes and weights", eliminate_common_subexpressions},
      {"reshape-chains", "reshape/flatten chains, no-op reshapes, size-1 transposes", collapse_reshapes},
      {"equivalent-forms", "equivalent writings of a block normalised to one form (see equivalent_forms.cpp)", normalize_equivalent_forms},
      {"canonicalize", "HardSwish, GELU and LayerNorm written out in primitives", canonicalize_ops},
      {"batchnorm-folding", "BatchNorm into Conv/Gemm weights", fold_batchnorm},
      {"squeeze-excite", "GAP-FC-act-FC-gate-scale -> SqueezeExcite", fuse_squeeze_excite},
      {"eca", "GAP-conv1d-sigmoid-scale -> Eca", fuse_eca},
      {"coord-attention", "directional pools, shared 1x1, two gates -> CoordAttention", fuse_coord_attention},
      {"global-query-attention", "one-query softmax attention -> GlobalQueryAttention", fuse_global_query_attention},
      {"gate-blend", "s*a + (1-s)*b -> GateBlend", fuse_gate_blend},
      {"operand-order", "Sub(c, x) -> Add(Mul(x, -1), c) for a constant c; Div(c, x) refused", reorder_constant_operands},
      {"conv-epilogue", "activation, gate blend and residual into the conv", fuse_conv_epilogue},
      {"dead-code-final", "whatever the fusions left unread", eliminate_dead_code},
  };
  return p;
}

std::vector<PassStats> run_passes(ir::Graph& g, PassContext& ctx, const std::vector<Pass>& passes) {
  std::vector<PassStats> stats;
  for (const auto& p : passes) {
    PassStats s;
    s.pass = p.name;
    s.nodes_before = g.nodes.size();
    const size_t log0 = ctx.log.size();
    ctx.current_pass = p.name;
    const auto t0 = std::chrono::steady_clock::now();
    s.rewrites = p.run(g, ctx);
    try {
      ir::verify(g);
    } catch (const Error& e) {
      fail(ErrorCategory::Internal, "pass '{}' left an invalid graph: {}", p.name, e.message());
    }
    s.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    s.nodes_after = g.nodes.size();
    s.log.assign(ctx.log.begin() + std::ptrdiff_t(log0), ctx.log.end());
    ctx.current_pass.clear();
    stats.push_back(std::move(s));
  }
  return stats;
}

}  // namespace vilrt::compiler
