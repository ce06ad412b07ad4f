// Loading a model file for the CLI: .vgraph (IR) or ONNX (sniffed by content, not extension).
// Throws vilrt::Error naming the file.
#pragma once

#include <filesystem>

#include "vilrt/ir/graph.h"

namespace vilrt::cli {

ir::Graph load_model(const std::filesystem::path& file);

}  // namespace vilrt::cli
