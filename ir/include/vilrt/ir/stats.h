// vilrt/ir/stats.h — model statistics for `vilrt inspect`: parameters per part, MACs, op histogram.
// Pure functions over a verified graph (shapes inferred). Thread-safe on const graphs.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "vilrt/ir/graph.h"

namespace vilrt::ir {

// Parameters: weights that layers learn — Conv/Gemm/MatMul operands, BatchNorm and LayerNorm
// scale/bias. BatchNorm running statistics (buffers) and scalar constants are not counted.
struct ParamStats {
  int64_t total = 0;
  std::map<std::string, int64_t> by_part;  // keyed by the weight name's first '.'-component
};
ParamStats count_params(const Graph& g);

// Multiply-accumulates in the fvcore convention (conv/linear MACs plus BN, LayerNorm, bilinear
// upsample and pooling terms as fvcore counts them). Training-only nodes are excluded.
struct MacStats {
  double total = 0;
  double conv_linear = 0;  // Conv, Gemm, MatMul only
  std::map<std::string, double> by_op;
};
MacStats count_macs(const Graph& g);

std::map<std::string, int64_t> op_histogram(const Graph& g, bool include_training_only = true);

}  // namespace vilrt::ir
