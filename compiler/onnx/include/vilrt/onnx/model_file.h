// vilrt/onnx/model_file.h — a model graph from a file, sniffed by content: a .vgraph (identifier
// "VGRF") or an ONNX file; a compiled plan (magic "VILRTPLN") is refused. What `vilrt compile`,
// `vilrt run` and the Python module's vilrt.compile() load.
// Ownership: returns a graph the caller owns. Thread-safety: no shared state.
// Failure: vilrt::Error naming the file — Io (missing, unreadable), InvalidArgument (a plan, or
// `shapes` given for a .vgraph), InvalidModel / Unsupported from the ONNX importer.
#pragma once

#include <filesystem>
#include <string>

#include "vilrt/ir/graph.h"

namespace vilrt::onnx {

// True when the file starts with the plan magic.
bool is_plan_file(const std::filesystem::path& file);

// `shapes` ("rgb:1x3x96x320,geo:1x3x96x320", as trtexec --shapes) fixes ONNX input shapes.
ir::Graph load_model_file(const std::filesystem::path& file, const std::string& shapes = "");

}  // namespace vilrt::onnx
