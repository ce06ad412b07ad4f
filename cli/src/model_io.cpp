#include "model_io.h"

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#ifdef VILRT_HAVE_ONNX
#include "vilrt/onnx/importer.h"
#endif

namespace vilrt::cli {

ir::Graph load_model(const std::filesystem::path& file) {
  const auto bytes = ir::read_file_bytes(file);
  if (ir::looks_like_vgraph(bytes)) return ir::deserialize(bytes, file.string());
#ifdef VILRT_HAVE_ONNX
  return onnx::import_onnx(file);
#else
  fail(ErrorCategory::InvalidModel, "'{}': not a .vgraph file (this build has no ONNX frontend)", file.string());
#endif
}

}  // namespace vilrt::cli
