// Element-wise and data-movement kernels: unary, broadcast binary, gate blend, BatchNorm, and the
// copies (reorder, reshape copy, concat slices, slice, transpose) — all eltwise.comp / convert.comp
// over strided views.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {

using K = plan::KernelKind;

void set_dims(Dispatch& d, const std::array<int64_t, 4>& dims) {
  d.params.set_i(shaders::kPiDims, int32_t(dims[0]), int32_t(dims[1]), int32_t(dims[2]), int32_t(dims[3]));
}

// Grid (w / 64, h, n * c); one beyond maxComputeWorkGroupCount is tiled by tile_grid.
void grid_nchw(Dispatch& d, const std::array<int64_t, 4>& dims) {
  const int64_t nc = dims[0] * dims[1];
  d.set_local(64, 1, 1);
  d.groups = {div_up(dims[3], 64), uint32_t(dims[2]), uint32_t(nc)};
}

// The element-wise code (ir::EwCode, the op table's; shader spec 14) of an element-wise kernel.
int unary_op(const plan::Kernel& k) {
  const auto& info = plan::kernel_kind_info(k.kind);
  if (!info.op) unsupported(k, "not an element-wise kind");
  if (const auto c = ir::eltwise_code(*info.op, k.attrs)) return int(*c);
  if (*info.op == ir::OpType::Gelu) unsupported(k, "Gelu approximate='" + ir::attr_string(*info.op, k.attrs, "approximate") + "'");
  unsupported(k, "not an element-wise kind");
}

// HardSigmoid's alpha / beta (attribute or the op table's default); unused (0) for other ops.
std::array<float, 2> hardsigmoid_params(const plan::Kernel& k, int op) {
  if (op != int(ir::EwCode::HardSigmoid)) return {0.f, 0.f};
  return {ir::attr_float(ir::OpType::HardSigmoid, k.attrs, "alpha"), ir::attr_float(ir::OpType::HardSigmoid, k.attrs, "beta")};
}

shaders::Precision copy_precision(plan::DType dt) {
  return dt == plan::DType::F32 ? shaders::Precision::F32 : shaders::Precision::F16Storage;
}

}  // namespace

Dispatch make_copy(const DTensor& src, const DTensor& dst, EncodeEnv& env, const std::string& label) {
  const auto al = env.align();
  // Into NC4HW4: whole texels. A texel fetch returns FP32 whatever the view's format, so an NC4HW4
  // source of the other dtype converts on the way (f32 -> f16 clamped to +-65504 like convert.comp).
  const bool tex_src = texel_readable(src, env.caps) && src.dims[1] == dst.dims[1];
  if (texel_output(dst, copy_precision(dst.dtype), env.caps) && (tex_src || (src.dtype == dst.dtype && scalar_texels_ok(src, env.caps)))) {
    Dispatch d = new_dispatch("eltwise", copy_precision(dst.dtype), label);
    const bool tex = tex_src;
    d.set_spec(shaders::kSpecEltwiseOp, 0);
    d.set_spec(shaders::kSpecEltwiseTex, tex ? 1 : 2);
    d.bind(0, dst, al, true);
    if (tex) d.bind_texel(1, src); else d.bind_texel_scalar(1, src);
    set_dims(d, dst.dims);
    const uint32_t l = env.caps.is_cpu() ? 8 : 64;
    d.set_local(l, 1, 1);
    d.groups = {div_up(dst.dims[0] * ((dst.dims[1] + 3) / 4) * dst.dims[2] * dst.dims[3], l), 1, 1};
    return d;
  }
  if (src.dtype == dst.dtype) {
    Dispatch d = new_dispatch("eltwise", copy_precision(dst.dtype), label);
    d.set_spec(shaders::kSpecEltwiseOp, 0);
    d.bind(0, dst, al, true);
    d.bind(1, src, al);
    set_dims(d, dst.dims);
    grid_nchw(d, dst.dims);
    return d;
  }
  if (!env.caps.fp16_storage) fail(ErrorCategory::Unsupported, "{}: FP16 tensors need storageBuffer16BitAccess", label);
  Dispatch d = new_dispatch("convert", shaders::Precision::F32, label);
  const bool to16 = dst.dtype == plan::DType::F16;
  d.set_spec(shaders::kSpecConvertDir, to16 ? 0 : 1);
  d.bind(to16 ? 0 : 2, dst, al, true);
  d.bind(to16 ? 1 : 3, src, al);
  set_dims(d, dst.dims);
  grid_nchw(d, dst.dims);
  return d;
}

void encode_eltwise(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const int op = unary_op(k);
  Dispatch d = new_dispatch("eltwise", a.precision, k.name);
  d.set_spec(shaders::kSpecEltwiseOp, op);
  const auto al = env.align();
  const size_t nin = op < ir::kEwFirstBinary ? 1 : op < ir::kEwFirstTernary ? 2 : 3;
  const auto hs = hardsigmoid_params(k, op);
  for (size_t i = 0; i < nin; ++i)
    if (i >= a.in.size() || !a.in[i]) unsupported(k, fmt::format("input {} missing", i));
  // Texel path: every tensor NC4HW4 on texel boundaries with the output's channels (no channel
  // broadcast), the output's padding lanes its own unless C % 4 == 0.
  // Otherwise, with such an output, operands of any layout read as single-channel texels.
  const bool tex_out = texel_output(a.out, a.precision, env.caps);
  bool tex = tex_out;
  for (size_t i = 0; i < nin && tex; ++i) tex = texel_operand(*a.in[i], a.out);
  bool scalar = tex_out && !tex;
  for (size_t i = 0; i < nin && scalar; ++i) scalar = a.in[i]->dtype == a.out.dtype && scalar_texels_ok(*a.in[i], env.caps);
  if (tex || scalar) {
    d.set_spec(shaders::kSpecEltwiseTex, tex ? 1 : 2);
    d.bind(0, a.out, al, true);
    for (size_t i = 0; i < nin; ++i) {
      const DTensor bt = a.in[i]->broadcast_to(a.out.dims);
      if (tex) d.bind_texel(uint32_t(1 + i), bt); else d.bind_texel_scalar(uint32_t(1 + i), bt);
    }
    d.params.set_f(shaders::kPfAct, hs[0], hs[1]);
    set_dims(d, a.out.dims);
    const uint32_t l = env.caps.is_cpu() ? 8 : 64;
    d.set_local(l, 1, 1);
    d.groups = {div_up(a.out.dims[0] * ((a.out.dims[1] + 3) / 4) * a.out.dims[2] * a.out.dims[3], l), 1, 1};
    out.push_back(std::move(d));
    return;
  }
  d.bind(0, a.out, al, true);
  for (size_t i = 0; i < nin; ++i) d.bind(uint32_t(1 + i), a.in[i]->broadcast_to(a.out.dims), al);
  d.params.set_f(shaders::kPfAct, hs[0], hs[1]);
  set_dims(d, a.out.dims);
  grid_nchw(d, a.out.dims);
  out.push_back(std::move(d));
}

void encode_batchnorm(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  if (a.in.size() < 5) unsupported(k, "BatchNorm needs 5 inputs");
  for (const auto& t : a.in)
    if (!t) unsupported(k, "BatchNorm input missing");
  if (a.in[0]->rank < 2) unsupported(k, "BatchNorm of rank < 2");
  DTensor x = *a.in[0], y = a.out;
  if (x.rank == 3) {  // [N, C, L] -> (N, C, 1, L)
    x.dims = {x.dims[1], x.dims[2], 1, x.dims[3]}, x.st = {x.st[1], x.st[2], 0, x.st[3]};
    y.dims = {y.dims[1], y.dims[2], 1, y.dims[3]}, y.st = {y.st[1], y.st[2], 0, y.st[3]};
  } else if (x.rank == 2) {
    x.dims = {x.dims[2], x.dims[3], 1, 1}, x.st = {x.st[2], x.st[3], 0, 0};
    y.dims = {y.dims[2], y.dims[3], 1, 1}, y.st = {y.st[2], y.st[3], 0, 0};
  }
  Dispatch d = new_dispatch("batchnorm", a.precision, k.name);
  const auto al = env.align();
  d.bind(0, y, al, true);
  d.bind(1, x, al);
  for (uint32_t i = 1; i < 5; ++i) d.bind(1 + i, *a.in[i], al);
  d.params.set_f(shaders::kPfEps, ir::attr_float(ir::OpType::BatchNorm, k.attrs, "epsilon"));
  set_dims(d, y.dims);
  grid_nchw(d, y.dims);
  out.push_back(std::move(d));
}

void encode_copy(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  if (a.in.empty() || !a.in[0]) unsupported(k, "copy without input");
  DTensor src = *a.in[0], dst = a.out;
  if (src.numel() != dst.numel()) unsupported(k, "copy between different element counts");
  if (src.dims != dst.dims) {  // reshape copy: both dense plain, flat over the output's last dim
    if (!src.is_dense_plain() || !dst.is_dense_plain()) unsupported(k, "reshape copy of a non-dense or packed tensor");
    const int64_t X = dst.dims[3], R = dst.numel() / X;
    src.dims = dst.dims = {1, 1, R, X};
    src.st = dst.st = {0, 0, X, 1};
    src.packed = dst.packed = false;
  }
  out.push_back(make_copy(src, dst, env, k.name));
}

void encode_concat(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  int64_t axis = ir::attr_int(k.attrs, "axis", 0, kernel_label(k));
  if (axis < 0) axis += a.out.rank;
  const size_t ax = size_t(axis + (4 - a.out.rank));
  if (ax > 3) unsupported(k, "concat axis out of range");
  int64_t off = 0;
  for (size_t i = 0; i < a.in.size(); ++i) {
    if (!a.in[i]) continue;
    DTensor dst = a.out;
    dst.dims = a.in[i]->dims;
    if (dst.packed && ax == 1) {
      if (off % 4) unsupported(k, "concat into a packed tensor at a channel offset not a multiple of 4");
      dst.byte_offset += VkDeviceSize(off / 4 * dst.st[1]) * dst.elem_size();
    } else {
      dst.byte_offset += VkDeviceSize(off * dst.st[ax]) * dst.elem_size();
    }
    dst.extent = a.out.extent - (dst.byte_offset - a.out.byte_offset);
    // A channel slice's padding lanes belong to the next slice, except for the last one.
    if (ax == 1) dst.owns_padding = a.out.owns_padding && off + a.in[i]->dims[1] == a.out.dims[1];
    out.push_back(make_copy(*a.in[i], dst, env, fmt::format("{}[{}]", k.name, i)));
    off += a.in[i]->dims[ax];
  }
}

void encode_slice(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = *a.in.at(0);
  if (x.packed) unsupported(k, "slice of a packed tensor");
  ir::Node n;
  n.name = k.name;
  n.op = ir::OpType::Slice;
  n.attrs = k.attrs;
  Shape xs(x.dims.begin() + (4 - x.rank), x.dims.end());
  const auto dims = ir::slice_dims(n, xs);
  DTensor src = x;
  src.dims = a.out.dims;
  for (size_t i = 0; i < dims.size(); ++i) {
    const size_t d = i + size_t(4 - x.rank);
    if (dims[i].step < 0) unsupported(k, "slice with a negative step");
    src.byte_offset += VkDeviceSize(dims[i].start * x.st[d]) * x.elem_size();
    src.st[d] = x.st[d] * dims[i].step;
  }
  src.extent = x.extent - (src.byte_offset - x.byte_offset);
  out.push_back(make_copy(src, a.out, env, k.name));
}

void encode_transpose(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = *a.in.at(0);
  if (x.packed || a.out.packed) unsupported(k, "transpose of a packed tensor");
  auto perm = ir::attr_ints(k.attrs, "perm", {}, kernel_label(k));
  const int r = x.rank;
  if (perm.empty())
    for (int i = r - 1; i >= 0; --i) perm.push_back(i);
  DTensor src = x;
  src.dims = a.out.dims;
  for (int i = 0; i < r; ++i) {
    int64_t p = perm[size_t(i)] < 0 ? perm[size_t(i)] + r : perm[size_t(i)];
    src.st[size_t(i + 4 - r)] = x.st[size_t(p + 4 - r)];
  }
  out.push_back(make_copy(src, a.out, env, k.name));
}

}  // namespace vilrt::vk
