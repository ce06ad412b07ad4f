// Loading model files for the CLI, sniffed by content: a plan (magic "VILRTPLN"), a .vgraph
// (identifier "VGRF") or ONNX. Throws vilrt::Error naming the file.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "vilrt/plan/plan.h"
#include "vilrt/ir/graph.h"

namespace CLI { class App; }

namespace vilrt::cli {

bool is_plan_file(const std::filesystem::path& file);

// A model graph from .vgraph or ONNX; `shapes` ("rgb:1x3x96x320,...") fixes ONNX input shapes.
ir::Graph load_model(const std::filesystem::path& file, const std::string& shapes = "");

// Adds the shared --shapes option to a subcommand.
void add_shapes_option(CLI::App* c, std::string& shapes);

}  // namespace vilrt::cli
