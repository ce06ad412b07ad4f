// Reader of the "vilrt-weights" v1 dump (models/python/export_weights.py; format in docs/model.md).
#include <cstring>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/models/litevilnet.h"

namespace vilrt::models {

void load_weight_dump(ir::Graph& g, const std::filesystem::path& bin_file) {
  std::filesystem::path json_file = bin_file;
  json_file.replace_extension(".json");
  const auto blob = ir::read_file_bytes(bin_file);
  std::ifstream jf(json_file);
  if (!jf) fail(ErrorCategory::Io, "'{}': no such file (the index of '{}')", json_file.string(), bin_file.string());
  nlohmann::json index;
  try {
    index = nlohmann::json::parse(jf);
  } catch (const std::exception& e) {
    fail(ErrorCategory::InvalidModel, "'{}': not valid JSON: {}", json_file.string(), e.what());
  }
  const std::string where = json_file.string();
  if (index.value("format", "") != "vilrt-weights")
    fail(ErrorCategory::InvalidModel, "'{}': field 'format' is not \"vilrt-weights\"", where);
  if (index.value("version", 0) != 1)
    fail(ErrorCategory::InvalidModel, "'{}': field 'version' = {} (this build reads version 1)", where, index.value("version", 0));
  if (index.value("dtype", "float32") != "float32")
    fail(ErrorCategory::Unsupported, "'{}': dtype {} (only float32)", where, index.value("dtype", ""));
  if (!index.contains("tensors") || !index["tensors"].is_object())
    fail(ErrorCategory::InvalidModel, "'{}': field 'tensors' missing", where);
  std::set<std::string> seen;
  for (const auto& [name, e] : index["tensors"].items()) {
    auto it = g.weights.find(name);
    if (it == g.weights.end()) fail(ErrorCategory::InvalidModel, "'{}': tensor '{}' is not a weight of the graph", where, name);
    Shape shape;
    try {
      shape = e.at("shape").get<Shape>();
    } catch (const std::exception&) {
      fail(ErrorCategory::InvalidModel, "'{}': tensor '{}': field 'shape' missing or not a list of ints", where, name);
    }
    if (shape.empty()) shape = {1};  // 0-d scalars
    if (numel(shape) != numel(it->second.shape))
      fail(ErrorCategory::InvalidModel, "'{}': tensor '{}' has shape {}, the graph expects {}", where, name,
           shape_str(shape), shape_str(it->second.shape));
    const uint64_t off = e.value("offset", uint64_t(0)), bytes = uint64_t(numel(shape)) * sizeof(float);
    if (off + bytes > blob.size())
      fail(ErrorCategory::InvalidModel, "'{}': tensor '{}' at offset {} + {} bytes lies past the end of '{}' ({} bytes)", where,
           name, off, bytes, bin_file.string(), blob.size());
    std::memcpy(it->second.ptr(), blob.data() + off, bytes);
    seen.insert(name);
  }
  for (const auto& [name, w] : g.weights)
    if (!seen.count(name) && name.rfind("const.", 0) != 0)
      fail(ErrorCategory::InvalidModel, "'{}': graph weight '{}' is missing from the dump", where, name);
}

}  // namespace vilrt::models
