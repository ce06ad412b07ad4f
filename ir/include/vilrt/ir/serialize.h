// vilrt/ir/serialize.h — .vgraph files (flatbuffers, schema ir/schema/vgraph.fbs).
//
// save: deterministic bytes for a given Graph. load: runs the flatbuffers verifier, checks the
// identifier and ir_version, converts, then runs ir::verify(); any failure throws vilrt::Error
// (Io for file problems, InvalidModel for content) naming what is wrong. Never crashes on bad bytes.
// Thread-safety: free functions without shared state.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "vilrt/ir/graph.h"

namespace vilrt::ir {

std::vector<uint8_t> serialize(const Graph& g);
Graph deserialize(std::span<const uint8_t> bytes, const std::string& origin = "<memory>");

void save(const Graph& g, const std::filesystem::path& file);
Graph load(const std::filesystem::path& file);

// True when the bytes start like a .vgraph file (identifier "VGRF").
bool looks_like_vgraph(std::span<const uint8_t> bytes);

std::vector<uint8_t> read_file_bytes(const std::filesystem::path& file);

}  // namespace vilrt::ir
