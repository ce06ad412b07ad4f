// vilrt/compiler/passes.h — graph-to-graph compiler passes and the pass manager.
//
// Every pass rewrites an ir::Graph in place and keeps what the graph computes: the reference
// executor gives the same outputs before and after (FP32, within 1e-5 relative; each pass has a test
// proving it, tests/compiler). A pass returns how many rewrites it made and logs one line per
// rewrite into the PassContext. Preconditions and guarantees of each pass: docs/passes.md.
// Input graphs must be verified (ir::verify); passes leave them verified (topologically ordered,
// shapes inferred). Fused ops created here are the compiler-internal IR ops (ir/include/vilrt/ir/ops.h).
//
// Thread-safety: none (passes mutate the graph). Failure: vilrt::Error(Internal) when a rewrite
// would break the graph (verification after the pass fails) — a compiler bug, never bad input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "vilrt/ir/graph.h"

namespace vilrt::compiler {

struct PassContext {
  std::vector<std::string> log;  // one line per rewrite, "pass: what"
  // Source nodes folded into each surviving node (by name); a node absent here stands for itself.
  std::map<std::string, std::vector<std::string>> origins;
  std::string current_pass;

  void note(const std::string& line) { log.push_back(current_pass.empty() ? line : current_pass + ": " + line); }
  // `keeper` now also computes what `absorbed` computed.
  void absorb(const std::string& keeper, const std::string& absorbed);
  std::vector<std::string> origins_of(const std::string& node) const;
};

using PassFn = int (*)(ir::Graph&, PassContext&);

struct Pass {
  const char* name;
  const char* summary;
  PassFn run;
};

// ---- the passes (each returns the number of rewrites) ----
// Removes training-only nodes and outputs, nodes nothing uses, and weights no node reads.
int eliminate_dead_code(ir::Graph& g, PassContext& ctx);
// Removes Identity and Dropout (inference: identity).
int eliminate_noops(ir::Graph& g, PassContext& ctx);
// Evaluates nodes whose inputs are all weights into new weights.
int fold_constants(ir::Graph& g, PassContext& ctx);
// Merges nodes computing the same op on the same inputs with the same attributes, and identical weights.
int eliminate_common_subexpressions(ir::Graph& g, PassContext& ctx);
// Collapses Reshape/Flatten chains into one Reshape, drops shape-preserving reshapes, and turns a
// Transpose that only moves size-1 dims into a Reshape.
int collapse_reshapes(ir::Graph& g, PassContext& ctx);
// Normalises equivalent writings of the same computation to the one form the matchers below
// recognise (transposes and reshapes, scale position, Linear/Gemm vs 1x1 conv, kept dims, the gate
// blend written b + s*(a - b)); the rule list heads equivalent_forms.cpp.
int normalize_equivalent_forms(ir::Graph& g, PassContext& ctx);
// Recognises decomposed ops through the pattern table in canonicalize.cpp: x*HardSigmoid(x) ->
// HardSwish, erf-form GELU -> Gelu, the ReduceMean/Sub/Pow/Sqrt/Div form of LayerNorm (with its
// Mul gamma / Add beta) -> LayerNorm, and a gamma / beta after an existing LayerNorm into it.
int canonicalize_ops(ir::Graph& g, PassContext& ctx);
// Folds BatchNorm into the preceding Conv / Gemm, else into a following 1x1 unpadded Conv, else
// rewrites it as a per-channel affine (depthwise 1x1 Conv).
int fold_batchnorm(ir::Graph& g, PassContext& ctx);
// LiteViLNet block patterns -> dedicated ops.
int fuse_squeeze_excite(ir::Graph& g, PassContext& ctx);
int fuse_eca(ir::Graph& g, PassContext& ctx);
int fuse_coord_attention(ir::Graph& g, PassContext& ctx);
int fuse_global_query_attention(ir::Graph& g, PassContext& ctx);
int fuse_gate_blend(ir::Graph& g, PassContext& ctx);
// Sub(c, x) with a constant c that no fusion took -> Add(Mul(x, -1), c); Div(c, x) is refused
// (Unsupported, naming the node): the plan's element-wise kernels read a computed operand first.
int reorder_constant_operands(ir::Graph& g, PassContext& ctx);
// Conv -> FusedConv, then folds into it a following activation, a GateBlend whose gate it
// produces, and a residual Add.
int fuse_conv_epilogue(ir::Graph& g, PassContext& ctx);

// ---- the same passes with caller options (the ONNX frontend runs these at import) ----
// These three need only a topologically ordered graph (canonicalize_ops also inferred shapes), not
// a verified one; fold_constants and canonicalize_ops re-infer shapes when done.

// Relative tolerance for every constant a pattern compares against (1/sqrt 2, 0.5, 1, the
// HardSigmoid 1/6 and 1/2, the exponent 2): |v - want| <= kPatternTolerance * max(1, |want|).
// One order below the 1e-5 the passes keep outputs within.
inline constexpr double kPatternTolerance = 1e-6;

struct FoldOptions {
  int64_t max_elements = int64_t(1) << 24;  // a larger result stays a node
  double max_macs = 0;                      // > 0: a node needing more MACs stays (naive reference loops)
  bool fold_graph_outputs = false;          // a graph output may become a weight
};
// fold_constants with limits: one pass in graph order (a chain of constant nodes folds at once).
int fold_constants(ir::Graph& g, PassContext& ctx, const FoldOptions& opts);

// Names the node a recognised pattern becomes, from the pattern's scope node (the node whose name
// says where the pattern sits in the model) and the op it becomes.
using FusedNameFn = std::function<std::string(const std::string& scope_node, ir::OpType fused)>;
struct CanonicalizeOptions {
  FusedNameFn name_fused;  // empty: the rewritten (last) node keeps its name
};
// canonicalize_ops with options; `per_pattern` (optional) receives rewrites by pattern name
// ("layernorm", "gelu", "hardswish", "layernorm-scale", "layernorm-shift").
int canonicalize_ops(ir::Graph& g, PassContext& ctx, const CanonicalizeOptions& opts,
                     std::map<std::string, int>* per_pattern = nullptr);

// Drops nodes whose outputs reach no graph or training output and weights nothing reads (and that
// are not outputs); training-only nodes that feed a training output stay. Keeps the node order.
// Returns the number of nodes and weights removed.
int remove_unreachable(ir::Graph& g, PassContext& ctx);

// The default pipeline, in order.
const std::vector<Pass>& default_pipeline();

struct PassStats {
  std::string pass;
  int rewrites = 0;
  size_t nodes_before = 0, nodes_after = 0;
  double ms = 0;
  std::vector<std::string> log;
};

// Runs `passes` in order (verifying the graph after each); returns per-pass statistics.
std::vector<PassStats> run_passes(ir::Graph& g, PassContext& ctx, const std::vector<Pass>& passes);

}  // namespace vilrt::compiler
