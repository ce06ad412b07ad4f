// common.glsl — shared by every kernel family: precision macros, the parameter block, tensor views,
// activations. Include right after #version.
//
// Precision: sfp = storage type of activations and weights in buffers, afp = arithmetic type.
//   -DSFP_F32          : sfp float,     afp float
//   -DSFP_F16          : sfp float16_t, afp float   (GL_EXT_shader_16bit_storage)
//   -DSFP_F16 -DAFP_F16: sfp float16_t, afp float16_t (+ GL_EXT_shader_explicit_arithmetic_types_float16)
#extension GL_EXT_control_flow_attributes : enable
// Spec-constant ids SPEC_*, parameter slots PI_* / PF_* (generated from
// shaders/include/vilrt/shaders/interface.def, the list the C++ encoders use too).
#include "vilrt_interface.glsl"
#if defined(SFP_F16)
#extension GL_EXT_shader_16bit_storage : require
#define sfp float16_t
#define sfpvec4 f16vec4
#else
#define sfp float
#define sfpvec4 vec4
#endif
#if defined(AFP_F16)
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#define afp float16_t
#define afpvec4 f16vec4
#else
#define afp float
#define afpvec4 vec4
#endif

// Workgroup size: spec constants SPEC_LOCAL_X..Z (the host picks them per device and kernel).
layout(local_size_x_id = SPEC_LOCAL_X, local_size_y_id = SPEC_LOCAL_Y, local_size_z_id = SPEC_LOCAL_Z) in;

// Parameter block (binding 0; C++ mirror: ParamBlock in runtime/vulkan/include/vilrt/vulkan/dispatch.h, 512 bytes).
//   pi[0..15]  : eight tensor views (view k describes storage binding k + 1), two ivec4 each:
//                strides (n, c, h, w) and (element offset, packshift, -, -)
//   pi[16..23] : family-specific integers (extents ...)
//   pf[0..7]   : family-specific floats
layout(std140, binding = 0) uniform Params {
  ivec4 pi[PI_COUNT];
  vec4 pf[PF_COUNT];
};
// Every read of the block goes through PI / PF, indexed with a runtime zero (pi[23].w, always 0; the
// host never sets it). lavapipe specialises a pipeline on each distinct value of a block field that
// a branch or loop bound reads at a constant offset ("inlined uniforms"), so every kernel shape would
// cost its own LLVM compile at its first dispatch; a non-constant offset keeps one compile per pipeline.
#define P_ZERO pi[PI_ZERO].w
#define PI(i) pi[P_ZERO + (i)]
#define PF(i) pf[P_ZERO + (i)]
// Workgroup / global invocation ids of the whole grid. A grid larger than the device's
// maxComputeWorkGroupCount runs as several dispatches (tiles); each tile's workgroup offset is
// pi[PI_GROUP_BASE].xyz (0 for an untiled dispatch). Shaders use these, never gl_WorkGroupID /
// gl_GlobalInvocationID directly.
#define GROUP_BASE uvec3(PI(PI_GROUP_BASE).xyz)
#define GROUP_ID (gl_WorkGroupID + GROUP_BASE)
#define GLOBAL_ID (gl_GlobalInvocationID + GROUP_BASE * gl_WorkGroupSize)

// Element index of logical (n, c, h, w) in view k. packshift 2 = NC4HW4 (c >> 2 blocks, c & 3 lane),
// 0 = plain strides. Broadcast dims have stride 0.
#define VST(k) PI(2 * (k))
#define VOFF(k) PI(2 * (k) + 1).x
#define VSH(k) PI(2 * (k) + 1).y
int vat(int k, int n, int c, int h, int w) {
  const ivec4 st = VST(k);
  const int sh = VSH(k);
  return VOFF(k) + n * st.x + (c >> sh) * st.y + h * st.z + w * st.w + (c & ((1 << sh) - 1));
}

#define BUF_RO(b, name) layout(std430, binding = b) readonly buffer name##_ { sfp name[]; };
#define BUF_WO(b, name) layout(std430, binding = b) writeonly buffer name##_ { sfp name[]; };
#define BUF_RW(b, name) layout(std430, binding = b) buffer name##_ { sfp name[]; };
#define BUF_F32_RO(b, name) layout(std430, binding = b) readonly buffer name##_ { float name[]; };
#define BUF_F32_RW(b, name) layout(std430, binding = b) buffer name##_ { float name[]; };

// Activations: ACT_* (plan::Activation values) and the element-wise codes EW_*, generated at build
// time from the op table ir/include/vilrt/ir/ops.def. Evaluated in FP32 in every variant.
#include "vilrt_op_codes.glsl"

// erf from erfc with fractional error < 1.2e-7 everywhere (Numerical Recipes' erfcc).
float erf_approx(float x) {
  const float z = abs(x);
  const float t = 1.0 / (1.0 + 0.5 * z);
  const float r = t * exp(-z * z - 1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418 +
                  t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 +
                  t * (-0.82215223 + t * 0.17087277)))))))));
  return x >= 0.0 ? 1.0 - r : r - 1.0;
}
float sigmoid_f(float x) { return 1.0 / (1.0 + exp(-x)); }
// clamp(x, lo, hi) that returns NaN for NaN (GLSL's min/max/clamp leave NaN undefined and drivers
// return an operand): comparisons with NaN are false, so x passes through. IEEE / PyTorch semantics.
float clamp_nan(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
vec4 clamp_nan(vec4 x, vec4 lo, vec4 hi) { return mix(mix(x, lo, lessThan(x, lo)), hi, greaterThan(x, hi)); }
// FP32 -> FP16 range: finite values saturate at +-65504; NaN and +-Inf pass (as the CPU's f2h).
float sat_f16(float x) { return isinf(x) ? x : clamp_nan(x, -65504.0, 65504.0); }
vec4 sat_f16(vec4 x) { return mix(clamp_nan(x, vec4(-65504.0), vec4(65504.0)), x, isinf(x)); }
float activate(int act, float x, float alpha, float beta) {
  if (act == ACT_RELU) return x < 0.0 ? 0.0 : x;
  if (act == ACT_HARDSWISH) return x * clamp_nan(x / 6.0 + 0.5, 0.0, 1.0);
  if (act == ACT_HARDSIGMOID) return clamp_nan(alpha * x + beta, 0.0, 1.0);
  if (act == ACT_SIGMOID) return sigmoid_f(x);
  if (act == ACT_SILU) return x * sigmoid_f(x);
  if (act == ACT_GELU) {
    // 0.5 x (1 + erf(x/sqrt2)); for x < 0 use 0.5 x erfc(|x|/sqrt2) directly (keeps relative accuracy).
    const float z = abs(x) * 0.70710678118654752;
    const float t = 1.0 / (1.0 + 0.5 * z);
    const float erfc_z = t * exp(-z * z - 1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418 +
                  t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 +
                  t * (-0.82215223 + t * 0.17087277)))))))));
    return x >= 0.0 ? x * (1.0 - 0.5 * erfc_z) : 0.5 * x * erfc_z;
  }
  if (act == ACT_GELU_TANH) {
    const float u = 0.7978845608028654 * (x + 0.044715 * x * x * x);
    return 0.5 * x * (1.0 + tanh(clamp_nan(u, -15.0, 15.0)));
  }
  return x;
}
