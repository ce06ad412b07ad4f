// Eligibility of the texel paths shared by the encoders (see kernels.h).
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

bool texel_device(plan::DType dt, const Capabilities& caps) {
  // Views span whole allocator blocks (64 MiB, or one larger allocation): ask for 2^24 texels.
  return (dt == plan::DType::F16 ? caps.texel_f16 : caps.texel_f32) && caps.max_texel_elements >= (1u << 24);
}

bool texel_readable(const DTensor& t, const Capabilities& caps) {
  return t.rank == 4 && t.packed && texel_compatible(t) && texel_device(t.dtype, caps);
}

bool texel_output(const DTensor& y, shaders::Precision p, const Capabilities& caps) {
  return texel_device(storage_of(p), caps) && y.rank == 4 && y.packed && texel_compatible(y) && (y.dims[1] % 4 == 0 || y.owns_padding);
}

bool texel_operand(const DTensor& t, const DTensor& y) {
  return t.rank == 4 && t.packed && t.dtype == y.dtype && texel_compatible(t) && t.dims[1] == y.dims[1];
}

bool scalar_texels_ok(const DTensor& t, const Capabilities& caps) {
  const bool f16 = t.dtype == plan::DType::F16;
  return (f16 ? caps.texel_r16 : caps.texel_r32) && caps.max_texel_elements >= (1u << 24) && t.byte_offset % t.elem_size() == 0;
}

}  // namespace vilrt::vk
