// Per-op importers and checkers (internal), grouped by file: ops_nn.cpp (compute ops),
// ops_shape.cpp (constants, shape computations and data movement). Listed in op_table.cpp.
#pragma once

#include "context.h"

namespace vilrt::onnx::detail {

// ops_nn.cpp
void check_conv(const NodeCtx&);
void import_conv(NodeCtx&);
void check_batchnorm(const NodeCtx&);
void import_batchnorm(NodeCtx&);
void import_gemm(NodeCtx&);
void import_matmul(NodeCtx&);
void import_clip(NodeCtx&);

// ops_einsum.cpp
void import_einsum(NodeCtx&);

// ops_nn.cpp (cont.)
void import_unary(NodeCtx&);        // Relu Sigmoid Erf Sqrt HardSigmoid HardSwish Neg Reciprocal + const-only
void import_binary(NodeCtx&);       // Add Sub Mul Div Pow + const-only comparisons
void check_reduce_mean(const NodeCtx&);
void import_reduce_mean(NodeCtx&);
void import_global_avg_pool(NodeCtx&);
void import_softmax(NodeCtx&);
void check_layernorm(const NodeCtx&);
void import_layernorm(NodeCtx&);
void check_dropout(const NodeCtx&);
void import_dropout(NodeCtx&);
void import_identity(NodeCtx&);

// ops_shape.cpp
void check_constant(const NodeCtx&);
void import_constant(NodeCtx&);
void import_shape(NodeCtx&);
void import_size(NodeCtx&);
void import_gather(NodeCtx&);
void import_cast(NodeCtx&);
void import_constant_of_shape(NodeCtx&);
void import_range(NodeCtx&);
void import_where(NodeCtx&);
void import_expand(NodeCtx&);
void import_concat(NodeCtx&);
void import_reshape(NodeCtx&);
void import_flatten(NodeCtx&);
void import_transpose(NodeCtx&);
void import_slice(NodeCtx&);
void import_split(NodeCtx&);
void import_squeeze(NodeCtx&);
void import_unsqueeze(NodeCtx&);
void check_resize(const NodeCtx&);
void import_resize(NodeCtx&);

// Shared helpers.
int64_t normalize_axis(int64_t axis, int64_t rank, const char* what);
std::string scalar_weight(NodeCtx& n, float v, const std::string& suffix);

}  // namespace vilrt::onnx::detail
