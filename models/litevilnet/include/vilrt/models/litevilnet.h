// vilrt/models/litevilnet.h — LiteViLNet built into the IR, exactly as the paper's Method section
// describes (readings of its open points: docs/model.md). Tensor and weight names mirror the
// PyTorch reference module tree (models/python/litevilnet.py), so a PyTorch weight dump loads
// parameter-for-parameter.
//
// Thread-safety: pure functions. Failure: vilrt::Error(InvalidArgument) for an input size that is
// not a positive multiple of 32; load_weight_dump throws Io/InvalidModel naming the file and tensor.
#pragma once

#include <cstdint>
#include <filesystem>

#include "vilrt/ir/graph.h"

namespace vilrt::models {

struct LiteViLNetOptions {
  int64_t height = 384;  // multiple of 32
  int64_t width = 1248;  // multiple of 32
  uint64_t seed = 0;     // seeded deterministic weights (non-trivial BatchNorm statistics)
  bool with_aux = true;  // keep the three training-only aux heads in the graph
};

// Builds the verified graph: inputs "rgb", "geo" (1x3xHxW), output "logits" (1x1xHxW);
// aux heads as training-only nodes with training outputs "aux.0".."aux.2".
ir::Graph build_litevilnet(const LiteViLNetOptions& opts = {});

// Replaces the graph's weights with those of a "vilrt-weights" v1 dump written by
// models/python/export_weights.py (FILE.bin beside FILE.json). Every graph weight must be in the
// dump with the same shape; dump tensors the graph does not use are an error too.
void load_weight_dump(ir::Graph& g, const std::filesystem::path& bin_file);

}  // namespace vilrt::models
