// ONNX-specific IR clean-up at the end of the import (internal). The graph passes themselves
// (constant folding, pattern recognition, dead-code removal) are compiler/passes' (vilrt/compiler/
// passes.h); this file adds what only an ONNX export needs: fused-node names from the PyTorch
// module scope and state-dict names for exporter-generated weights.
// Graph must be topologically sorted.
#pragma once

#include "vilrt/ir/graph.h"

namespace vilrt::onnx::detail {

// Folds weight-only nodes (outputs up to kMaxConstElements, work up to 1e9 MACs), recognises the
// decomposed LayerNorm / GELU / HardSwish (fused nodes named "<scope>/<Op>", counts in
// g.metadata["onnx.fused.*"]), then drops unreachable nodes and unread weights.
void clean_up(ir::Graph& g, bool fold_constants, bool fuse_patterns);

// Gives exporter-generated weight names ("onnx::Conv_1870", e.g. a Conv that absorbed a BatchNorm)
// the module path of their one consumer: node "/rgb/stage0/stage0.0/stage0.0.0/Conv" input 1 ->
// "rgb.stage0.0.0.weight" (input 2 -> ".bias"), so that parameters group by model part.
void name_anonymous_weights(ir::Graph& g);

}  // namespace vilrt::onnx::detail
