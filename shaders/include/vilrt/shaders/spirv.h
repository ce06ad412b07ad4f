// vilrt/shaders/spirv.h — the SPIR-V of every shader family and precision variant, embedded at build
// time (shaders/CMakeLists.txt holds the variant table; the GLSL sources sit beside it).
//
// Ownership: static read-only data. Thread-safety: immutable. Failure: find() returns nullptr for a
// (family, precision) pair that is not built; nothing throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace vilrt::shaders {

// Storage type / arithmetic type of a variant (GLSL macros sfp / afp).
enum class Precision : uint8_t {
  F32 = 0,         // sfp = float,     afp = float
  F16Storage = 1,  // sfp = float16_t, afp = float     (needs storageBuffer16BitAccess)
  F16Arith = 2,    // sfp = float16_t, afp = float16_t (also needs shaderFloat16)
};
const char* to_string(Precision p);

struct Spirv {
  std::string_view family;
  Precision precision;
  const uint32_t* code;
  size_t words;
};

std::span<const Spirv> all();
const Spirv* find(std::string_view family, Precision p);

}  // namespace vilrt::shaders
