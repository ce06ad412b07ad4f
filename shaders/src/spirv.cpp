#include "vilrt/shaders/spirv.h"

namespace vilrt::shaders {

const char* to_string(Precision p) {
  switch (p) {
    case Precision::F32: return "f32";
    case Precision::F16Storage: return "f16s";
    case Precision::F16Arith: return "f16a";
  }
  return "?";
}

const Spirv* find(std::string_view family, Precision p) {
  for (const Spirv& s : all())
    if (s.family == family && s.precision == p) return &s;
  return nullptr;
}

}  // namespace vilrt::shaders
