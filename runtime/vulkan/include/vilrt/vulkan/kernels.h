// vilrt/vulkan/kernels.h — host side of the kernel families: turn one plan kernel (kind, conv and
// epilogue parameters, attributes) over device tensors into dispatches of the embedded shaders.
// The dispatch table is keyed by plan::KernelKind (kernel_table.cpp); each family's encoder lives in
// its own file (kernels_<family>.cpp).
//
// Thread-safety: pure functions (scratch allocation goes through the caller's callback).
// Failure: Error(Unsupported) with the reason when a kernel cannot run on this device or has no
// shader for its form (the caller then runs it on the CPU); Error(Internal) on inconsistent input.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vilrt/ir/attr.h"
#include "vilrt/plan/plan.h"
#include "vilrt/shaders/spirv.h"
#include "vilrt/vulkan/capabilities.h"
#include "vilrt/vulkan/dispatch.h"

namespace vilrt::vk {

struct EncodeEnv {
  const Capabilities& caps;
  // Device scratch memory for intermediates a kernel family needs (partials, pooled vectors);
  // owned by the caller, alive as long as the dispatches.
  std::function<DTensor(const Shape&, plan::DType)> scratch;
  VkDeviceSize align() const { return std::max<VkDeviceSize>(caps.min_storage_offset_alignment, 4); }
};

// How a weight operand is laid out in device memory for the kernel reading it. The texel forms are
// arrays of RGBA texels (4 elements each), zero-padded to whole channel quads.
enum class WeightPack : uint8_t {
  Dense = 0,      // the plan's layout
  ConvTexel = 1,  // conv4.comp: [ceil(OC/4)][ceil(C/4)][KH][KW][4 input lanes] texels of 4 output channels
  DwTexel = 2,    // dw4.comp:   [ceil(C/4)][KH][KW] texels of 4 channels
};
// Elements of a weight of plan shape `shape` in `pack` (shape [OC, C, KH, KW]; 1-D shapes: [n]).
int64_t packed_weight_elements(WeightPack pack, const Shape& shape);
// The dense weight (plan shape, FP32 values) rearranged into `pack`.
std::vector<float> pack_weight(WeightPack pack, const Shape& shape, const std::vector<float>& dense);

struct KernelArgs {
  const plan::Kernel& k;
  shaders::Precision precision;            // variant every dispatch of this kernel uses
  std::vector<std::optional<DTensor>> in;  // operands in plan order (weights too); nullopt = omitted
  DTensor out;
};

using EncodeFn = void (*)(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);

struct KernelRow {
  plan::KernelKind kind;
  EncodeFn encode;
  bool fp32_math_only;  // the family accumulates in FP32 whatever the variant (no f16a build)
};

// The packing kernel a wants for its weight operand i, decided from a's activation views (the weight
// entry itself may be a placeholder). Dense unless a texel family can run the kernel.
WeightPack weight_pack(const KernelArgs& a, size_t i, const Capabilities& caps);

// The row for a kind, or nullptr when the Vulkan backend has no shader for it.
const KernelRow* kernel_row(plan::KernelKind kind);
// Encodes a kernel; throws Error(Unsupported, reason) when this form cannot run on the device.
std::vector<Dispatch> encode_kernel(const KernelArgs& a, EncodeEnv& env);

// storage dtype of a precision variant
inline plan::DType storage_of(shaders::Precision p) {
  return p == shaders::Precision::F32 ? plan::DType::F32 : plan::DType::F16;
}

// ---- family encoders (kernels_*.cpp) ----
void encode_conv(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_eltwise(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_batchnorm(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_copy(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_concat(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_slice(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_transpose(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_reduce(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_softmax(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_layernorm(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_resize(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_eca(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_se(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_coordatt(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_gqa(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);
void encode_matmul(const KernelArgs&, EncodeEnv&, std::vector<Dispatch>&);

// A copy/convert dispatch from src to dst (same logical dims; layouts and dtypes may differ).
Dispatch make_copy(const DTensor& src, const DTensor& dst, EncodeEnv& env, const std::string& label);

// Texel paths (kernels_texel.cpp): y can be written as whole NC4HW4 texels by a family in variant p
// on this device (and its padding lanes are its own unless C % 4 == 0); t can be read as texels
// alongside y (NC4HW4 on texel boundaries with y's channel count: no channel broadcast).
bool texel_output(const DTensor& y, shaders::Precision p, const Capabilities& caps);
// The device reads RGBA texels of dt (with views as large as the backend makes them).
bool texel_device(plan::DType dt, const Capabilities& caps);
// t can be read as RGBA texels on this device: rank 4, NC4HW4, on texel boundaries.
bool texel_readable(const DTensor& t, const Capabilities& caps);
bool texel_operand(const DTensor& t, const DTensor& y);
// t (any layout) can be read as single-channel texels (R32F / R16F) on this device.
bool scalar_texels_ok(const DTensor& t, const Capabilities& caps);

// Common helpers for encoders.
Dispatch new_dispatch(const std::string& family, shaders::Precision p, const std::string& label);
[[noreturn]] void unsupported(const plan::Kernel& k, const std::string& why);
// Loop iterations one shader invocation may run, in total over its loops: CPU implementations
// (llvmpipe) end an invocation after 65,535 loop iterations (a guard against endless loops),
// silently. Encoders split longer work across invocations, workgroups or passes, and refuse
// (check_loop: Error(Unsupported) naming the kernel) what they cannot split.
inline constexpr int64_t kMaxInvocationLoop = 32768;
void check_loop(const plan::Kernel& k, int64_t iterations, const std::string& what);
// "Conv2d 'name'": how errors name kernel k. Encoders read attributes through the ir accessors
// (ir::attr_float(k.attrs, name, def, kernel_label(k)), ...), which throw Error(InvalidModel) on a
// value of the wrong kind.
std::string kernel_label(const plan::Kernel& k);

}  // namespace vilrt::vk
