// vilrt/reference/kernels.h — naive FP32 reference kernels, one per IR op: the numerical truth.
//
// These are plain loops written for obvious correctness (accumulation in double where a sum is
// long), never for speed. Every optimised backend (CPU, Vulkan) is tested against run_node().
// Thread-safety: pure functions. Failure: vilrt::Error(InvalidModel) on malformed nodes/shapes,
// Unsupported on attribute values the op does not implement.
#pragma once

#include <string>
#include <vector>

#include "vilrt/ir/graph.h"
#include "vilrt/tensor.h"

namespace vilrt::ref {

// Runs one node on host tensors; inputs[i] == nullptr marks an omitted optional input.
// Output shapes come from the op table's shape inference.
std::vector<Tensor> run_node(const ir::Node& n, const std::vector<const Tensor*>& inputs);

bool has_kernel(ir::OpType op);

// Scalar activation functions shared by fused kernels (compiler passes, CPU backend).
float relu(float x);
float hardsigmoid(float x, float alpha = 1.f / 6.f, float beta = 0.5f);
float hardswish(float x);
float sigmoid(float x);
float gelu(float x);       // exact: 0.5 x (1 + erf(x / sqrt 2))
float gelu_tanh(float x);  // tanh approximation
// Epilogue activation (the op table's activation rows); alpha / beta are HardSigmoid's. Unsupported
// for a value the table lacks.
float activate(ir::Activation a, float x, float alpha, float beta);

}  // namespace vilrt::ref
