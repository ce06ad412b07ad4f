// vilrt/onnx/importer.h — ONNX (opsets 11..17) -> ir::Graph.
//
// The importer parses the ModelProto with protobuf (Debian's libonnx-dev), folds initializers,
// Constant nodes and shape-only subgraphs (Shape/Gather/Concat/... chains) into constants, maps
// every remaining node to IR ops through one explicit table (compiler/onnx/src/op_table.cpp),
// recognises the decomposed LayerNorm / GELU / HardSwish patterns, and returns a verified graph
// (ir::verify passed, shapes inferred). Initializer names are kept as IR weight names.
//
// Ownership: returns the graph by value; nothing is retained. Thread-safety: the functions keep no
// shared state and may run concurrently.
// Failure (vilrt::Error):
//   Io              — file missing/unreadable, external-data file missing or short;
//   InvalidModel    — bytes that are not an ONNX model, a truncated file, a malformed graph;
//   Unsupported     — ops, attribute values, dtypes or dynamic dimensions vilrt does not implement;
//                     the message lists EVERY offending node, one line each:
//                     "node 12 'Conv_12' (Conv): attribute 'auto_pad' = 'SAME_UPPER' is not supported"
//   InvalidArgument — ImportOptions that do not fit the model (e.g. a shape for an unknown input).
// Never crashes on malformed bytes (fuzzed: tests/onnx/fuzz).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "vilrt/ir/graph.h"

namespace vilrt::onnx {

struct ImportOptions {
  // Static shapes for graph inputs, like `trtexec --shapes=rgb:1x3x384x1248`. Required for inputs
  // with a dynamic (symbolic or missing) dimension; for a static input it must match the rank.
  std::map<std::string, Shape> input_shapes;
  // Recognise decomposed LayerNorm / GELU / HardSwish subgraphs and replace them by one IR op.
  bool fuse_patterns = true;
  // Rename exporter-generated weights ("onnx::Conv_1870") after their consumer's module path
  // ("rgb.stage0.0.0.weight") so that parameters group by model part in `vilrt inspect`.
  bool name_anonymous_weights = true;
  // Evaluate IR nodes whose inputs are all weights (e.g. Transpose of an initializer) at import.
  bool fold_constants = true;
  // Directory holding external-data files; defaults to the model file's directory (import_onnx)
  // and is required for import_onnx_bytes of a model with external data.
  std::filesystem::path external_data_dir;
};

// Imports an .onnx file.
ir::Graph import_onnx(const std::filesystem::path& file, const ImportOptions& opts = {});

// Imports serialized ModelProto bytes; `origin` names the source in error messages.
ir::Graph import_onnx_bytes(std::span<const uint8_t> bytes, const std::string& origin = "<memory>",
                            const ImportOptions& opts = {});

// Cheap sniff for the CLI: the extension is ".onnx", or the first bytes look like a serialized
// ModelProto (field 1 ir_version varint, then a ModelProto field). Never throws; false for
// .vgraph files and unreadable paths.
bool is_onnx_file(const std::filesystem::path& file);
bool looks_like_onnx(std::span<const uint8_t> bytes);

// The ONNX op types the importer accepts (for `vilrt inspect --ops` and docs/onnx.md tests).
std::vector<std::string> supported_ops();

// Parses a `--shapes`-style spec "rgb:1x3x96x320,geo:1x3x96x320" into ImportOptions::input_shapes.
// Throws InvalidArgument naming the malformed entry.
std::map<std::string, Shape> parse_shapes(const std::string& spec);

}  // namespace vilrt::onnx
