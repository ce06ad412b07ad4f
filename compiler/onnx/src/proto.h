// Protobuf-level helpers (internal): parse ModelProto bytes, read TensorProto data (raw, typed
// fields or external files) into a Const. Failures throw vilrt::Error naming the tensor/file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include <onnx/onnx_pb.h>

#include "const.h"

namespace vilrt::onnx::detail {

// Parses and sanity-checks a ModelProto (InvalidModel for bytes that are not ONNX / truncated).
void parse_model(std::span<const uint8_t> bytes, const std::string& origin, ::onnx::ModelProto& out);

// Reads a tensor's values. ext_dir: directory of external-data files (empty = external data is an
// error). Throws vilrt::Error: Io (external file missing/short), InvalidModel (sizes disagree),
// Unsupported (dtype such as float16/string).
Const read_tensor(const ::onnx::TensorProto& t, const std::filesystem::path& ext_dir);

}  // namespace vilrt::onnx::detail
