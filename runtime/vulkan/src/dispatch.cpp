#include "vilrt/vulkan/dispatch.h"

#include <algorithm>

#include "vilrt/error.h"

namespace vilrt::vk {

std::array<int64_t, 4> pad4(const Shape& s) {
  if (s.size() > 4) fail(ErrorCategory::Unsupported, "Vulkan kernels take tensors of rank <= 4, not {}", shape_str(s));
  std::array<int64_t, 4> d{1, 1, 1, 1};
  for (size_t i = 0; i < s.size(); ++i) d[4 - s.size() + i] = s[i];
  return d;
}

bool DTensor::is_dense_plain() const {
  if (packed) return false;
  int64_t e = 1;
  for (int i = 3; i >= 0; --i) {
    if (dims[size_t(i)] != 1 && st[size_t(i)] != e) return false;
    e *= dims[size_t(i)];
  }
  return true;
}

DTensor DTensor::broadcast_to(const std::array<int64_t, 4>& to) const {
  DTensor t = *this;
  for (size_t i = 0; i < 4; ++i) {
    if (dims[i] == to[i]) continue;
    if (dims[i] != 1) fail(ErrorCategory::Internal, "broadcast of dim {} from {} to {}", i, dims[i], to[i]);
    t.st[i] = 0;
    t.dims[i] = to[i];
  }
  return t;
}

DTensor dense_tensor(VkBuffer buffer, VkDeviceSize byte_offset, const Shape& shape, plan::DType dtype, plan::Layout layout) {
  DTensor t;
  t.buffer = buffer;
  t.byte_offset = byte_offset;
  t.dtype = dtype;
  t.rank = int(shape.size());
  t.dims = pad4(shape);
  t.packed = layout == plan::Layout::NC4HW4;
  const auto st = plan::dense_strides(layout, shape);
  for (size_t i = 0; i < shape.size(); ++i) t.st[4 - shape.size() + i] = st[i];
  for (size_t i = 0; i < 4; ++i)
    if (t.dims[i] == 1 && i < 4 - shape.size()) t.st[i] = 0;
  t.extent = VkDeviceSize(plan::dense_elements(layout, shape)) * plan::dtype_size(dtype);
  return t;
}

DTensor binding_tensor(const plan::Binding& b, VkBuffer arena, VkDeviceSize arena_offset) {
  DTensor t;
  t.buffer = arena;
  t.byte_offset = arena_offset + b.offset;
  t.extent = b.extent;
  t.dtype = b.dtype;
  t.rank = int(b.shape.size());
  t.dims = pad4(b.shape);
  t.packed = b.layout == plan::Layout::NC4HW4;
  t.owns_padding = b.view_of < 0;
  for (size_t i = 0; i < b.shape.size(); ++i) t.st[4 - b.shape.size() + i] = b.strides[i];
  return t;
}

void Dispatch::bind(uint32_t slot, const DTensor& t, VkDeviceSize align, bool written) {
  if (slot >= kMaxViews) fail(ErrorCategory::Internal, "dispatch '{}': view slot {} out of range", label, slot);
  const VkDeviceSize base = t.byte_offset / align * align;
  const VkDeviceSize rem = t.byte_offset - base;
  if (rem % t.elem_size()) fail(ErrorCategory::Internal, "dispatch '{}': offset {} not aligned to its element", label, t.byte_offset);
  buffers[slot] = {t.buffer, base, std::max<VkDeviceSize>(rem + t.extent, 16)};
  writes[slot] = written;
  for (int d = 0; d < 4; ++d) {
    if (t.st[size_t(d)] > INT32_MAX) fail(ErrorCategory::Unsupported, "dispatch '{}': stride beyond int32", label);
    params.i[view_slot(slot)][d] = int32_t(t.st[size_t(d)]);
  }
  params.i[view_slot(slot) + 1][0] = int32_t(rem / t.elem_size());
  params.i[view_slot(slot) + 1][1] = t.packed ? 2 : 0;
}

bool texel_compatible(const DTensor& t) {
  const VkDeviceSize texel = 4 * t.elem_size();
  if (t.byte_offset % texel) return false;
  if (!t.packed) return true;  // a flat texel array (packed weights): only its start matters
  for (int d = 0; d < 4; ++d)
    if (t.st[size_t(d)] % 4) return false;
  return true;
}

void Dispatch::bind_texel(uint32_t slot, const DTensor& t) {
  if (slot >= kMaxViews) fail(ErrorCategory::Internal, "dispatch '{}': texel slot {} out of range", label, slot);
  if (!texel_compatible(t)) fail(ErrorCategory::Internal, "dispatch '{}': view {} is not texel-aligned", label, slot);
  const VkDeviceSize texel = 4 * t.elem_size();
  if (t.byte_offset / texel > VkDeviceSize(INT32_MAX)) fail(ErrorCategory::Unsupported, "dispatch '{}': texel offset beyond int32", label);
  texels[slot] = {t.buffer, t.byte_offset, std::max((t.extent + texel - 1) / texel * texel, texel), t.dtype};
  for (int d = 0; d < 4; ++d) params.i[view_slot(slot)][d] = t.packed ? int32_t(t.st[size_t(d)] / 4) : 0;
  params.i[view_slot(slot) + 1][0] = int32_t(t.byte_offset / texel);
  params.i[view_slot(slot) + 1][1] = 0;
}

void Dispatch::bind_texel_scalar(uint32_t slot, const DTensor& t) {
  if (slot >= kMaxViews) fail(ErrorCategory::Internal, "dispatch '{}': texel slot {} out of range", label, slot);
  const VkDeviceSize es = t.elem_size();
  if (t.byte_offset % es || t.byte_offset / es > VkDeviceSize(INT32_MAX))
    fail(ErrorCategory::Internal, "dispatch '{}': element offset of view {} unusable", label, slot);
  texels[slot] = {t.buffer, t.byte_offset, std::max<VkDeviceSize>(t.extent, es), t.dtype, true};
  for (int d = 0; d < 4; ++d) {
    if (t.st[size_t(d)] > INT32_MAX) fail(ErrorCategory::Unsupported, "dispatch '{}': stride beyond int32", label);
    params.i[view_slot(slot)][d] = int32_t(t.st[size_t(d)]);
  }
  params.i[view_slot(slot) + 1][0] = int32_t(t.byte_offset / es);
  params.i[view_slot(slot) + 1][1] = t.packed ? 2 : 0;
}

void Dispatch::bind_raw(uint32_t slot, const BufferRange& r, bool written) {
  buffers.at(slot) = r;
  writes.at(slot) = written;
}

void Dispatch::set_spec(shaders::SpecId id, int32_t value) {
  for (auto& [k, v] : key.spec)
    if (k == id) { v = value; return; }
  key.spec.emplace_back(id, value);
  std::sort(key.spec.begin(), key.spec.end());
}

void Dispatch::set_local(uint32_t x, uint32_t y, uint32_t z) {
  set_spec(shaders::kSpecLocalX, int32_t(x));
  set_spec(shaders::kSpecLocalY, int32_t(y));
  set_spec(shaders::kSpecLocalZ, int32_t(z));
}

std::array<uint32_t, 3> Dispatch::local() const {
  std::array<uint32_t, 3> l{1, 1, 1};
  for (auto& [k, v] : key.spec)
    if (k >= shaders::kSpecLocalX && k <= shaders::kSpecLocalZ) l[k - shaders::kSpecLocalX] = uint32_t(v);
  return l;
}

void tile_grid(std::vector<Dispatch>& ds, const std::array<uint32_t, 3>& max_groups) {
  std::vector<Dispatch> out;
  out.reserve(ds.size());
  for (Dispatch& d : ds) {
    const auto& g = d.groups;
    bool fits = true;
    for (size_t i = 0; i < 3; ++i) {
      if (g[i] == 0 || max_groups[i] == 0) fail(ErrorCategory::Internal, "dispatch '{}': empty grid or workgroup limit in dim {}", d.label, i);
      if (g[i] > uint32_t(INT32_MAX)) fail(ErrorCategory::Unsupported, "dispatch '{}': {} workgroups in dim {}", d.label, g[i], i);
      fits = fits && g[i] <= max_groups[i];
    }
    if (fits) {  // (a tile always fits)
      out.push_back(std::move(d));
      continue;
    }
    const std::array<uint32_t, 3> total = g;
    for (uint32_t z = 0; z < total[2]; z += max_groups[2])
      for (uint32_t y = 0; y < total[1]; y += max_groups[1])
        for (uint32_t x = 0; x < total[0]; x += max_groups[0]) {
          Dispatch t = d;
          t.groups = {std::min(max_groups[0], total[0] - x), std::min(max_groups[1], total[1] - y), std::min(max_groups[2], total[2] - z)};
          t.params.set_i(shaders::kPiGroupBase, int32_t(x), int32_t(y), int32_t(z));  // .w: the shaders' zero
          out.push_back(std::move(t));
        }
  }
  ds = std::move(out);
}

}  // namespace vilrt::vk
