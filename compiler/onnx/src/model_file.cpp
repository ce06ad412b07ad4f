#include "vilrt/onnx/model_file.h"

#include <cstring>
#include <fstream>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/plan/plan.h"

namespace vilrt::onnx {

bool is_plan_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  char magic[sizeof(plan::kMagic)] = {};
  return in.read(magic, sizeof(magic)) && std::memcmp(magic, plan::kMagic, sizeof(magic)) == 0;
}

ir::Graph load_model_file(const std::filesystem::path& file, const std::string& shapes) {
  const auto bytes = ir::read_file_bytes(file);
  if (ir::looks_like_vgraph(bytes)) {
    if (!shapes.empty())
      fail(ErrorCategory::InvalidArgument, "--shapes applies to ONNX models; '{}' is a .vgraph with static shapes", file.string());
    return ir::deserialize(bytes, file.string());
  }
  if (bytes.size() >= sizeof(plan::kMagic) && std::memcmp(bytes.data(), plan::kMagic, sizeof(plan::kMagic)) == 0)
    fail(ErrorCategory::InvalidArgument, "'{}' is a compiled plan; this command takes a model (.vgraph or .onnx)", file.string());
  ImportOptions o;
  if (!shapes.empty()) o.input_shapes = parse_shapes(shapes);
  return import_onnx_bytes(bytes, file.string(), o);
}

}  // namespace vilrt::onnx
