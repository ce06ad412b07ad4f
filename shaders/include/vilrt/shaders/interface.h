// vilrt/shaders/interface.h — the C++ side of the shader interface (interface.def): every
// specialization-constant id and parameter-block slot by name, as the GLSL shaders see them through
// the generated vilrt_interface.glsl (SPEC_<NAME>, PI_<NAME>, PF_<NAME>). Constants only.
#pragma once

#include <cstdint>

namespace vilrt::shaders {

// Specialization-constant ids: the plan-recorded ones (same values as plan::SpecId) and the encoders'.
enum SpecId : uint32_t {
#define VILRT_PLAN_SPEC(name, id) kSpec##name = id,
#define VILRT_SPEC(name, id) kSpec##name = id,
#include "vilrt/shaders/interface.def"
};

// ivec4 slots of the parameter block's pi[] (kPiCount of them).
enum ParamISlot : uint32_t {
#define VILRT_PARAM_I(name, slot) kPi##name = slot,
#include "vilrt/shaders/interface.def"
};

// vec4 slots of the parameter block's pf[] (kPfCount of them).
enum ParamFSlot : uint32_t {
#define VILRT_PARAM_F(name, slot) kPf##name = slot,
#include "vilrt/shaders/interface.def"
};

}  // namespace vilrt::shaders
