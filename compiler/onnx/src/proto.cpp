#include "proto.h"

#include <climits>
#include <cstring>
#include <fstream>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"

namespace vilrt::onnx::detail {

void parse_model(std::span<const uint8_t> bytes, const std::string& origin, ::onnx::ModelProto& m) {
  if (bytes.empty()) fail(ErrorCategory::InvalidModel, "'{}' is empty, not an ONNX model", origin);
  if (ir::looks_like_vgraph(bytes))
    fail(ErrorCategory::InvalidModel, "'{}' is a .vgraph file, not an ONNX model (load it with ir::load)", origin);
  if (bytes.size() > size_t(INT_MAX))
    fail(ErrorCategory::Unsupported, "'{}' is {} bytes; protobuf files over 2 GiB must keep weights as external data",
         origin, bytes.size());
  if (!m.ParseFromArray(bytes.data(), int(bytes.size())))
    fail(ErrorCategory::InvalidModel,
         "'{}' is not a valid ONNX model: protobuf parsing failed after reading {} bytes (the file is truncated, "
         "corrupt, or not an ONNX file)",
         origin, bytes.size());
  if (m.ir_version() <= 0)
    fail(ErrorCategory::InvalidModel, "'{}' is not an ONNX model: it has no ir_version field", origin);
  if (!m.has_graph())
    fail(ErrorCategory::InvalidModel, "'{}' is not a complete ONNX model: it has no graph (truncated file?)", origin);
  if (m.opset_import_size() == 0 && m.ir_version() >= 3)
    fail(ErrorCategory::InvalidModel, "'{}' has no opset_import (truncated file?)", origin);
}

namespace {

size_t elem_size(int32_t dt) {
  switch (dt) {
    case kFloat: case kInt32: case kUint32: return 4;
    case kDouble: case kInt64: case kUint64: return 8;
    case kInt16: case kUint16: return 2;
    case kInt8: case kUint8: case kBool: return 1;
    default: return 0;
  }
}

template <typename T>
T load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

void from_raw(Const& c, const char* p, size_t n) {
  if (is_float_dtype(c.dtype)) c.f.resize(n); else c.i.resize(n);
  for (size_t k = 0; k < n; ++k) {
    switch (c.dtype) {
      case kFloat: c.f[k] = load<float>(p + 4 * k); break;
      case kDouble: c.f[k] = float(load<double>(p + 8 * k)); break;
      case kInt64: c.i[k] = load<int64_t>(p + 8 * k); break;
      case kUint64: c.i[k] = int64_t(load<uint64_t>(p + 8 * k)); break;
      case kInt32: c.i[k] = load<int32_t>(p + 4 * k); break;
      case kUint32: c.i[k] = load<uint32_t>(p + 4 * k); break;
      case kInt16: c.i[k] = load<int16_t>(p + 2 * k); break;
      case kUint16: c.i[k] = load<uint16_t>(p + 2 * k); break;
      case kInt8: c.i[k] = load<int8_t>(p + k); break;
      case kUint8: c.i[k] = load<uint8_t>(p + k); break;
      case kBool: c.i[k] = load<uint8_t>(p + k) != 0; break;
      default: break;
    }
  }
}

std::string read_external(const ::onnx::TensorProto& t, const std::filesystem::path& dir, size_t want) {
  std::string location;
  int64_t offset = 0, length = -1;
  for (const auto& kv : t.external_data()) {
    try {
      if (kv.key() == "location") location = kv.value();
      else if (kv.key() == "offset") offset = std::stoll(kv.value());
      else if (kv.key() == "length") length = std::stoll(kv.value());
    } catch (const std::exception&) {
      fail(ErrorCategory::InvalidModel, "tensor '{}': external_data '{}' = '{}' is not a number", t.name(), kv.key(), kv.value());
    }
  }
  if (location.empty()) fail(ErrorCategory::InvalidModel, "tensor '{}' has external data without a 'location'", t.name());
  const std::filesystem::path rel(location);
  if (rel.is_absolute() || location.find("..") != std::string::npos)
    fail(ErrorCategory::InvalidModel, "tensor '{}': external data location '{}' must be a relative path inside the model's directory",
         t.name(), location);
  if (dir.empty())
    fail(ErrorCategory::Io, "tensor '{}' keeps its data in external file '{}', but the model was given as bytes; set "
         "ImportOptions::external_data_dir", t.name(), location);
  const auto file = dir / rel;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    fail(ErrorCategory::Io, "tensor '{}': external data file '{}' is missing (keep it next to the .onnx file)", t.name(), file.string());
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) fail(ErrorCategory::Io, "tensor '{}': cannot stat external data file '{}': {}", t.name(), file.string(), ec.message());
  if (offset < 0 || uint64_t(offset) > size)
    fail(ErrorCategory::Io, "tensor '{}': offset {} is beyond the end of '{}' ({} bytes)", t.name(), offset, file.string(), size);
  if (length < 0) length = int64_t(size) - offset;
  if (uint64_t(length) != want)
    fail(ErrorCategory::InvalidModel, "tensor '{}': external data length is {} bytes, the shape needs {}", t.name(), length, want);
  if (uint64_t(offset) + uint64_t(length) > size)
    fail(ErrorCategory::Io, "tensor '{}': external data file '{}' is {} bytes, needs {} (truncated?)", t.name(), file.string(), size,
         uint64_t(offset) + uint64_t(length));
  std::ifstream f(file, std::ios::binary);
  std::string buf(want, '\0');
  f.seekg(offset);
  f.read(buf.data(), std::streamsize(want));
  if (!f) fail(ErrorCategory::Io, "tensor '{}': cannot read {} bytes from '{}'", t.name(), want, file.string());
  return buf;
}

template <typename Field>
void check_count(const ::onnx::TensorProto& t, const Field& f, int64_t n) {
  if (int64_t(f.size()) != n)
    fail(ErrorCategory::InvalidModel, "tensor '{}': shape {} needs {} values, the file holds {}", t.name(),
         shape_str(Shape(t.dims().begin(), t.dims().end())), n, f.size());
}

}  // namespace

Const read_tensor(const ::onnx::TensorProto& t, const std::filesystem::path& ext_dir) {
  Const c;
  c.dtype = t.data_type();
  if (!is_float_dtype(c.dtype) && !is_int_dtype(c.dtype))
    fail(ErrorCategory::Unsupported, "tensor '{}' has dtype {}; only float32 (and integer tensors in shape computations) are "
         "supported", t.name(), dtype_name(c.dtype));
  if (t.has_segment()) fail(ErrorCategory::Unsupported, "tensor '{}' is segmented", t.name());
  c.shape.assign(t.dims().begin(), t.dims().end());
  int64_t n;
  try {
    n = checked_numel(c.shape);
  } catch (const ConstError& e) {
    fail(ErrorCategory::InvalidModel, "tensor '{}': {}", t.name(), e.msg);
  }
  const size_t want = size_t(n) * elem_size(c.dtype);
  if (t.data_location() == ::onnx::TensorProto::EXTERNAL) {
    const std::string buf = read_external(t, ext_dir, want);
    from_raw(c, buf.data(), size_t(n));
    return c;
  }
  if (t.has_raw_data()) {
    if (t.raw_data().size() != want)
      fail(ErrorCategory::InvalidModel, "tensor '{}': raw data is {} bytes, shape {} of {} needs {}", t.name(), t.raw_data().size(),
           shape_str(c.shape), dtype_name(c.dtype), want);
    from_raw(c, t.raw_data().data(), size_t(n));
    return c;
  }
  switch (c.dtype) {
    case kFloat: check_count(t, t.float_data(), n); c.f.assign(t.float_data().begin(), t.float_data().end()); break;
    case kDouble: check_count(t, t.double_data(), n); for (double v : t.double_data()) c.f.push_back(float(v)); break;
    case kInt64: check_count(t, t.int64_data(), n); c.i.assign(t.int64_data().begin(), t.int64_data().end()); break;
    case kUint32: case kUint64:
      check_count(t, t.uint64_data(), n);
      for (uint64_t v : t.uint64_data()) c.i.push_back(int64_t(v));
      break;
    default:  // int32, int16, int8, uint16, uint8, bool live in int32_data
      check_count(t, t.int32_data(), n);
      for (int32_t v : t.int32_data()) c.i.push_back(c.dtype == kBool ? (v != 0) : v);
      break;
  }
  return c;
}

}  // namespace vilrt::onnx::detail
