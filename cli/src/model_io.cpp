#include "model_io.h"

#include <CLI/CLI.hpp>
#include <cstring>
#include <fstream>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#ifdef VILRT_HAVE_ONNX
#include "vilrt/onnx/model_file.h"
#endif

namespace vilrt::cli {

bool is_plan_file(const std::filesystem::path& file) {
  // A .plan file is read as a plan whatever its contents, so an empty or damaged one gets the plan
  // loader's message (not the ONNX importer's).
  if (file.extension() == ".plan") return true;
#ifdef VILRT_HAVE_ONNX
  return onnx::is_plan_file(file);
#else
  std::ifstream in(file, std::ios::binary);
  char magic[sizeof(plan::kMagic)] = {};
  return in.read(magic, sizeof(magic)) && std::memcmp(magic, plan::kMagic, sizeof(magic)) == 0;
#endif
}

ir::Graph load_model(const std::filesystem::path& file, const std::string& shapes) {
#ifdef VILRT_HAVE_ONNX
  return onnx::load_model_file(file, shapes);
#else
  const auto bytes = ir::read_file_bytes(file);
  if (ir::looks_like_vgraph(bytes)) {
    if (!shapes.empty())
      fail(ErrorCategory::InvalidArgument, "--shapes applies to ONNX models; '{}' is a .vgraph with static shapes", file.string());
    return ir::deserialize(bytes, file.string());
  }
  fail(ErrorCategory::InvalidModel, "'{}': not a .vgraph file (this build has no ONNX frontend)", file.string());
#endif
}

void add_shapes_option(CLI::App* c, std::string& shapes) {
  c->add_option("--shapes", shapes, "ONNX input shapes, e.g. rgb:1x3x384x1248,geo:1x3x384x1248 (as trtexec --shapes)");
}

}  // namespace vilrt::cli
