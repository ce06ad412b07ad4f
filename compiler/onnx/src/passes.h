// IR clean-up run at the end of the import (internal): constant folding of weight-only nodes,
// recognition of decomposed LayerNorm / GELU / HardSwish, dead-code removal.
// Graph must be topologically sorted; fuse_patterns needs inferred shapes (g.values).
#pragma once

#include "vilrt/ir/graph.h"

namespace vilrt::onnx::detail {

// Replaces every node whose inputs are all weights by its value (computed by the reference
// kernels), when the result has at most kMaxConstElements elements.
void fold_weight_nodes(ir::Graph& g);

struct FuseStats {
  int layernorm = 0, gelu = 0, hardswish = 0;
};
FuseStats fuse_patterns(ir::Graph& g);

// Gives exporter-generated weight names ("onnx::Conv_1870", e.g. a Conv that absorbed a BatchNorm)
// the module path of their one consumer: node "/rgb/stage0/stage0.0/stage0.0.0/Conv" input 1 ->
// "rgb.stage0.0.0.weight" (input 2 -> ".bias"), so that parameters group by model part.
void name_anonymous_weights(ir::Graph& g);

// Drops nodes whose outputs reach no graph output, and weights nothing reads.
void remove_dead(ir::Graph& g);

}  // namespace vilrt::onnx::detail
