#version 450
#extension GL_GOOGLE_include_directive : require
// convert — dtype conversion between FP32 and FP16 tensors of the same logical dims (any layouts /
// strides): the reorders at FP32-island boundaries. Spec 14: 0 = f32 -> f16, 1 = f16 -> f32.
// Views / bindings: 0 Y16 (f16), 1 X32 (f32), 2 Y32 (f32), 3 X16 (f16). pi[16] = (N, C, H, W).
#include "common.glsl"
#extension GL_EXT_shader_16bit_storage : require
layout(constant_id = SPEC_CONVERT_DIR) const int DIR = 0;
layout(std430, binding = 1) writeonly buffer Y16_ { float16_t Y16[]; };
layout(std430, binding = 2) readonly buffer X32_ { float X32[]; };
layout(std430, binding = 3) writeonly buffer Y32_ { float Y32[]; };
layout(std430, binding = 4) readonly buffer X16_ { float16_t X16[]; };

void main() {
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w;
  const int w = int(GLOBAL_ID.x), h = int(GROUP_ID.y);  // local y = z = 1
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  if (w >= W || h >= H) return;
  if (DIR == 0) Y16[vat(0, n, c, h, w)] = float16_t(sat_f16(X32[vat(1, n, c, h, w)]));
  else Y32[vat(2, n, c, h, w)] = float(X16[vat(3, n, c, h, w)]);
}
