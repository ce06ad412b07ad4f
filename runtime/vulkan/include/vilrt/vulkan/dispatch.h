// vilrt/vulkan/dispatch.h — what one compute dispatch needs, independent of plans: device tensor
// views, the 512-byte parameter block every shader reads (binding 0), the pipeline key and the
// workgroup count. Kernel-family encoders (kernels.h) produce these; the recorder turns a sequence
// of them into one command buffer with the barriers they need.
//
// Value types; no ownership of Vulkan objects (buffers belong to the allocator's users).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/shaders/interface.h"
#include "vilrt/tensor.h"
#include "vilrt/vulkan/pipelines.h"

namespace vilrt::vk {

// A tensor in device memory as a kernel sees it: logical dims padded at the front to rank 4 (n, c,
// h, w), element strides per logical dim (0 = broadcast), NC4HW4 packing of the c dim, dtype.
struct DTensor {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize byte_offset = 0;  // of element 0
  VkDeviceSize extent = 0;       // bytes from byte_offset to one past the last element
  plan::DType dtype = plan::DType::F32;
  std::array<int64_t, 4> dims{1, 1, 1, 1};
  std::array<int64_t, 4> st{0, 0, 0, 0};
  bool packed = false;           // NC4HW4: element (n,c,h,w) at n*st0 + (c/4)*st1 + h*st2 + w*st3 + c%4
  int rank = 4;                  // the logical rank before padding
  bool owns_padding = true;      // NC4HW4 padding lanes of the last channel quad are this tensor's own
                                 // (false for a concat slice: they may be the next slice's channels)

  size_t elem_size() const { return plan::dtype_size(dtype); }
  int64_t numel() const { return dims[0] * dims[1] * dims[2] * dims[3]; }
  // Plain and dense over (n, c, h, w) in this order.
  bool is_dense_plain() const;
  // Same tensor, strides broadcast against `to` (numpy rules on the padded dims).
  DTensor broadcast_to(const std::array<int64_t, 4>& to) const;
};

// A dense tensor of `shape` (rank <= 4) at byte_offset of buffer.
DTensor dense_tensor(VkBuffer buffer, VkDeviceSize byte_offset, const Shape& shape, plan::DType dtype,
                     plan::Layout layout = plan::Layout::Plain);
// A plan binding placed in `arena` (whose byte 0 is arena_offset in the VkBuffer).
DTensor binding_tensor(const plan::Binding& b, VkBuffer arena, VkDeviceSize arena_offset);
std::array<int64_t, 4> pad4(const Shape& s);  // front-padded to rank 4; throws Unsupported above 4

// The uniform parameter block (GLSL: shaders/common.glsl, `Params`). std140: ivec4 / vec4 arrays.
// Slots are named in shaders/include/vilrt/shaders/interface.def (shaders::kPi* / kPf*): pi[0..15]
// hold the eight tensor views (two slots each, view_slot()), pi[16..22] and pf[] family-specific
// values; pi[kPiZero].w is the shaders' runtime zero and is never set.
struct alignas(16) ParamBlock {
  int32_t i[shaders::kPiCount][4] = {};
  float f[shaders::kPfCount][4] = {};

  // Writes the four components of ivec4 slot s / vec4 slot s (components not given: 0).
  void set_i(shaders::ParamISlot s, int32_t x, int32_t y = 0, int32_t z = 0, int32_t w = 0) {
    i[s][0] = x, i[s][1] = y, i[s][2] = z, i[s][3] = w;
  }
  void set_f(shaders::ParamFSlot s, float x, float y = 0.f, float z = 0.f, float w = 0.f) {
    f[s][0] = x, f[s][1] = y, f[s][2] = z, f[s][3] = w;
  }
};
static_assert(sizeof(ParamBlock) == 512, "ParamBlock must match shaders/common.glsl Params (512 bytes)");
inline constexpr uint32_t kMaxViews = 8;
static_assert(shaders::kPiViews + 2 * kMaxViews <= shaders::kPiDims, "the views overlap the family slots");
// First of the two ivec4 slots of view k: (strides n, c, h, w), then (element offset, packshift, -, -).
inline constexpr uint32_t view_slot(uint32_t k) { return shaders::kPiViews + 2 * k; }

struct BufferRange {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0, range = 0;
};

// A uniform texel buffer binding: RGBA texels of the dtype (one texel = 4 elements). The view spans
// the whole VkBuffer (one view per buffer and format; the shader adds the absolute texel offset), so
// every view a pipeline sees has the same size: CPU implementations specialise their code on view
// properties such as power-of-two sizes. offset/range are the bytes read (barriers only).
// scalar = single-channel texels (R32F / R16F: one element each) for views of any layout.
struct TexelRange {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0, range = 0;
  plan::DType dtype = plan::DType::F32;
  bool scalar = false;
};
inline VkDeviceSize texel_bytes(const TexelRange& t) { return (t.scalar ? 1 : 4) * plan::dtype_size(t.dtype); }

struct Dispatch {
  PipelineKey key;                                 // family, precision, spec constants (local size: kSpecLocalX..Z)
  std::array<BufferRange, kMaxBuffers> buffers{};  // binding i+1; empty = the dummy buffer
  std::array<TexelRange, kMaxBuffers> texels{};    // binding kFirstTexel+i; empty = the dummy view
  std::array<bool, kMaxBuffers> writes{};          // binding i+1 is written by this dispatch
  ParamBlock params;
  std::array<uint32_t, 3> groups{1, 1, 1};
  std::string label;

  // Binds t to storage binding `slot` + 1 and fills view `slot` (slot < kMaxViews), aligning the
  // descriptor offset down to `align` and putting the remainder into the view's element offset.
  void bind(uint32_t slot, const DTensor& t, VkDeviceSize align, bool written = false);
  // Binds t as RGBA texels to texel binding kFirstTexel + slot and fills view `slot` in texel units:
  // strides / 4 and the texel offset of element 0 in its VkBuffer. t must start on a texel and (if
  // NC4HW4) have strides that are multiples of 4 elements: texel_compatible() says so.
  void bind_texel(uint32_t slot, const DTensor& t);
  // Binds t as single-channel texels (one element each) to texel binding kFirstTexel + slot and
  // fills view `slot` in elements (strides as they are, element offset in its buffer): any layout.
  void bind_texel_scalar(uint32_t slot, const DTensor& t);
  // Binds a raw range (no view) to storage binding slot + 1.
  void bind_raw(uint32_t slot, const BufferRange& r, bool written = false);
  void set_spec(shaders::SpecId id, int32_t value);  // keeps key.spec sorted; ids: interface.def
  void set_local(uint32_t x, uint32_t y = 1, uint32_t z = 1);
  std::array<uint32_t, 3> local() const;
};

// t can be bound as RGBA texels: starts on a texel and, if NC4HW4, every stride is a multiple of 4.
bool texel_compatible(const DTensor& t);

inline uint32_t div_up(int64_t a, int64_t b) { return uint32_t((a + b - 1) / b); }

// Splits every dispatch of ds whose grid exceeds max_groups (the device's maxComputeWorkGroupCount)
// in some dimension into tiles that fit, in place and in order: each tile is a copy with its own
// workgroup count and its offset in pi[kPiGroupBase].xyz (the shaders' GROUP_ID / GLOBAL_ID add it).
// Dispatches that fit are left as they are; applying it twice changes nothing. Throws
// Error(Unsupported) when a grid has more than 2^31 workgroups in a dimension (ids are int32).
void tile_grid(std::vector<Dispatch>& ds, const std::array<uint32_t, 3>& max_groups);

}  // namespace vilrt::vk
