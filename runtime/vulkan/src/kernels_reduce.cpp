// Reductions and the attention families: GAP / ReduceMean, softmax, LayerNorm, ECA, SE, Coordinate
// Attention, global-query attention (split-N partials + combine), all FP32 inside.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {

const DTensor& need(const KernelArgs& a, size_t i) {
  if (i >= a.in.size() || !a.in[i]) unsupported(a.k, fmt::format("input {} missing", i));
  return *a.in[i];
}

// x as (N, C, H, W): rank 4 as is, rank 3 [N, C, L] as (N, C, 1, L).
DTensor nchw(DTensor t) {
  if (t.rank == 3) {
    t.dims = {t.dims[1], t.dims[2], 1, t.dims[3]};
    t.st = {t.st[1], t.st[2], 0, t.st[3]};
  }
  return t;
}

// x can be read as RGBA texels by the texel families (pool4, scale4) in variant p on this device.
bool texel_input(const DTensor& x, shaders::Precision p, const Capabilities& caps) {
  return x.dtype == storage_of(p) && texel_readable(x, caps);
}
// The texel families accumulate in FP32: an f16a request runs their f16 storage build.
shaders::Precision texel_precision(shaders::Precision p) {
  return p == shaders::Precision::F16Arith ? shaders::Precision::F16Storage : p;
}
uint32_t flat_local(const EncodeEnv& env) { return env.caps.is_cpu() ? 8 : 64; }
// pi[kPiDims] = (N, C, H, W) of x.
void set_dims(Dispatch& d, const DTensor& x) {
  d.params.set_i(shaders::kPiDims, int32_t(x.dims[0]), int32_t(x.dims[1]), int32_t(x.dims[2]), int32_t(x.dims[3]));
}

Dispatch reduce_dispatch(const DTensor& x, const DTensor& y, bool rh, bool rw, bool f32_out, shaders::Precision p, EncodeEnv& env,
                         const std::string& label);

// One pool4 dispatch: mean over h and/or w of the NC4HW4 texels x into y (any layout; f32 scratch when
// f32_out).
Dispatch pool4_dispatch(const DTensor& x, const DTensor& y, bool rh, bool rw, bool f32_out, shaders::Precision p, EncodeEnv& env,
                        const std::string& label) {
  Dispatch d = new_dispatch("pool4", texel_precision(p), label);
  d.bind(f32_out ? 2 : 0, y, env.align(), true);
  d.bind_texel(1, x);
  d.set_spec(shaders::kSpecReduceH, rh);
  d.set_spec(shaders::kSpecReduceW, rw);
  d.set_spec(shaders::kSpecReduceOutF32, f32_out);
  set_dims(d, x);
  const int64_t lines = rh ? (rw ? 1 : x.dims[3]) : x.dims[2];
  const uint32_t l = flat_local(env);
  d.set_local(l, 1, 1);
  d.groups = {div_up(x.dims[0] * ((x.dims[1] + 3) / 4) * lines, l), 1, 1};
  return d;
}

// mean over h and/or w of x into a view (scratch f32 when f32_out), appended to out.
void reduce_into(std::vector<Dispatch>& out, const DTensor& x, const DTensor& y, bool rh, bool rw, bool f32_out, shaders::Precision p,
                 EncodeEnv& env, const std::string& label) {
  const int64_t H = x.dims[2], W = x.dims[3];
  if (texel_input(x, p, env.caps) && (rh ? H : 1) <= kMaxInvocationLoop && (rw ? W : 1) <= kMaxInvocationLoop) {
    if (rh && rw && H * W > kMaxInvocationLoop) {  // two passes: rows (into packed f32 scratch), then the column
      const int64_t C4 = (x.dims[1] + 3) / 4;
      DTensor rows = env.scratch({x.dims[0] * C4 * 4 * H}, plan::DType::F32);
      rows = dense_tensor(rows.buffer, rows.byte_offset, {x.dims[0], x.dims[1], H, 1}, plan::DType::F32, plan::Layout::NC4HW4);
      out.push_back(pool4_dispatch(x, rows, false, true, true, p, env, label + ".rows"));
      out.push_back(pool4_dispatch(rows, y, true, false, f32_out, p, env, label));
      return;
    }
    out.push_back(pool4_dispatch(x, y, rh, rw, f32_out, p, env, label));
    return;
  }
  // reduce.comp: a workgroup of 64 strides over the reduced extent, then a 6-level tree.
  auto iterations = [](int64_t n) { return (n + 63) / 64 + 6; };
  const int64_t extent = (rh ? H : 1) * (rw ? W : 1);
  if (iterations(extent) <= kMaxInvocationLoop) {
    out.push_back(reduce_dispatch(x, y, rh, rw, f32_out, p, env, label));
    return;
  }
  if (rh && rw && iterations(H) <= kMaxInvocationLoop && iterations(W) <= kMaxInvocationLoop) {
    // two passes: row means (scratch in the storage dtype the shader reads), then their mean
    const plan::DType sdt = storage_of(p);
    DTensor rows = env.scratch({x.dims[0] * x.dims[1] * H}, sdt);
    rows = dense_tensor(rows.buffer, rows.byte_offset, {x.dims[0], x.dims[1], H, 1}, sdt);
    out.push_back(reduce_dispatch(x, rows, false, true, false, p, env, label + ".rows"));
    out.push_back(reduce_dispatch(rows, y, true, false, f32_out, p, env, label));
    return;
  }
  fail(ErrorCategory::Unsupported, "{}: mean over {} elements runs {} loop iterations per invocation (at most {})", label, extent,
       iterations(extent), kMaxInvocationLoop);
}

// mean over h and/or w of x into a view (scratch f32 when f32_out): the storage-buffer shader.
Dispatch reduce_dispatch(const DTensor& x, const DTensor& y, bool rh, bool rw, bool f32_out, shaders::Precision p, EncodeEnv& env,
                         const std::string& label) {
  Dispatch d = new_dispatch("reduce", p, label);
  const auto al = env.align();
  d.bind(f32_out ? 2 : 0, y, al, true);
  d.bind(1, x, al);
  d.set_spec(shaders::kSpecReduceH, rh);
  d.set_spec(shaders::kSpecReduceW, rw);
  d.set_spec(shaders::kSpecReduceOutF32, f32_out);
  set_dims(d, x);
  d.set_local(64, 1, 1);
  d.groups = {rw ? 1u : uint32_t(x.dims[3]), rh ? 1u : uint32_t(x.dims[2]), uint32_t(x.dims[0] * x.dims[1])};
  return d;
}

DTensor f32_scratch(EncodeEnv& env, const Shape& s) { return env.scratch(s, plan::DType::F32); }

// y = x * s; mode 0: s per channel (f32 [N, C]); 1: CA maps (f32 [N, C, H + W], or with maps_packed
// the [N][C4][H + W][4] texel layout scale4 reads).
Dispatch chanscale(const DTensor& x, const DTensor& y, const DTensor& s, int mode, shaders::Precision p, EncodeEnv& env,
                   const std::string& label, bool maps_packed = false) {
  if (texel_input(x, p, env.caps) && y.packed && texel_compatible(y) && (y.dims[1] % 4 == 0 || y.owns_padding) &&
      (mode == 0 || (maps_packed && texel_compatible(s)))) {
    Dispatch d = new_dispatch("scale4", texel_precision(p), label);
    d.bind(0, y, env.align(), true);
    d.bind_texel(1, x);
    if (mode == 0) d.bind(2, s, env.align()); else d.bind_texel(2, s);
    const int npx = 8;
    d.set_spec(shaders::kSpecTexelNpx, npx);
    d.set_spec(shaders::kSpecScaleMode, mode);
    set_dims(d, x);
    const uint32_t l = flat_local(env);
    d.set_local(l, 1, 1);
    d.groups = {div_up(x.dims[0] * ((x.dims[1] + 3) / 4) * x.dims[2] * ((x.dims[3] + npx - 1) / npx), l), 1, 1};
    return d;
  }
  Dispatch d = new_dispatch("chanscale", p, label);
  const auto al = env.align();
  d.bind(0, y, al, true);
  d.bind(1, x, al);
  d.bind(2, s, al);
  d.set_spec(shaders::kSpecScaleMode, mode);
  set_dims(d, x);
  d.set_local(64, 1, 1);
  d.groups = {div_up(x.dims[3], 64), uint32_t(x.dims[2]), uint32_t(x.dims[0] * x.dims[1])};
  return d;
}

}  // namespace

void encode_reduce(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x0 = need(a, 0);
  bool rh = false, rw = false;
  if (k.kind == plan::KernelKind::GlobalAveragePool) {
    if (x0.rank != 4 && x0.rank != 3) unsupported(k, "GlobalAveragePool of rank other than 3/4");
    rh = x0.rank == 4;
    rw = true;
  } else {
    auto axes = ir::attr_ints(k.attrs, "axes", {}, kernel_label(k));
    if (axes.empty()) unsupported(k, "ReduceMean over all axes");
    for (int64_t ax : axes) {
      const int64_t p = (ax < 0 ? ax + x0.rank : ax) + (4 - x0.rank);
      if (p == 2) rh = true;
      else if (p == 3) rw = true;
      else unsupported(k, "ReduceMean over a leading axis");
    }
  }
  DTensor y = a.out;
  if (k.kind == plan::KernelKind::ReduceMean && ir::attr_int(k.attrs, "keepdims", 1, kernel_label(k)) == 0) {
    // the same elements as with keepdims = 1: a dense output viewed with the reduced dims kept as 1
    if (!y.is_dense_plain()) unsupported(k, "ReduceMean with keepdims=0 into a non-dense output");
    Shape keep;
    for (size_t i = size_t(4 - x0.rank); i < 4; ++i) keep.push_back((i == 2 && rh) || (i == 3 && rw) ? 1 : x0.dims[i]);
    const VkDeviceSize extent = y.extent;
    y = dense_tensor(y.buffer, y.byte_offset, keep, y.dtype);
    y.extent = extent;
  }
  reduce_into(out, x0, y, rh, rw, false, a.precision, env, k.name);
}

void encode_softmax(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = need(a, 0);
  if (!x.is_dense_plain() || !a.out.is_dense_plain()) unsupported(k, "softmax of a non-dense tensor");
  int64_t axis = ir::attr_int(k.attrs, "axis", -1, kernel_label(k));
  if (axis < 0) axis += x.rank;
  const size_t ax = size_t(axis + 4 - x.rank);
  int64_t outer = 1, inner = 1;
  for (size_t i = 0; i < ax; ++i) outer *= x.dims[i];
  for (size_t i = ax + 1; i < 4; ++i) inner *= x.dims[i];
  const int64_t len = x.dims[ax];
  if (outer > INT32_MAX || inner > INT32_MAX || len > INT32_MAX) unsupported(k, "softmax extent beyond int32");
  // three strided passes over the row and three tree reductions per invocation (local size 128)
  check_loop(k, 3 * ((len + 127) / 128) + 3 * 7, fmt::format("softmax over {} elements", len));
  DTensor xv = x, yv = a.out;
  xv.st = yv.st = {0, len * inner, 1, inner};
  Dispatch d = new_dispatch("softmax", a.precision, k.name);
  const auto al = env.align();
  d.bind(0, yv, al, true);
  d.bind(1, xv, al);
  d.params.set_i(shaders::kPiSoftmaxShape, int32_t(outer), int32_t(inner), int32_t(len));
  d.set_local(128, 1, 1);
  d.groups = {uint32_t(inner), uint32_t(outer), 1};
  out.push_back(std::move(d));
}

void encode_layernorm(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = need(a, 0);
  if (!x.is_dense_plain() || !a.out.is_dense_plain()) unsupported(k, "LayerNorm of a non-dense tensor");
  int64_t axis = ir::attr_int(k.attrs, "axis", -1, kernel_label(k));
  if (axis < 0) axis += x.rank;
  int64_t rows = 1;
  for (size_t i = 0; i < size_t(axis + 4 - x.rank); ++i) rows *= x.dims[i];
  const int64_t len = x.numel() / rows;
  if (rows > INT32_MAX || len > INT32_MAX) unsupported(k, "LayerNorm extent beyond int32");
  check_loop(k, 3 * ((len + 127) / 128) + 2 * 7, fmt::format("LayerNorm over {} elements", len));
  DTensor xv = x, yv = a.out;
  xv.st = yv.st = {0, 0, len, 1};
  Dispatch d = new_dispatch("layernorm", a.precision, k.name);
  const auto al = env.align();
  d.bind(0, yv, al, true);
  d.bind(1, xv, al);
  const bool sc = a.in.size() > 1 && a.in[1], bi = a.in.size() > 2 && a.in[2];
  if (sc) d.bind(2, *a.in[1], al);
  if (bi) d.bind(3, *a.in[2], al);
  d.params.set_i(shaders::kPiLayerNormShape, int32_t(rows), int32_t(len), sc, bi);
  d.params.set_f(shaders::kPfEps, ir::attr_float(k.attrs, "epsilon", 1e-5f, kernel_label(k)));
  d.set_local(128, 1, 1);
  d.groups = {uint32_t(rows), 1, 1};
  out.push_back(std::move(d));
}

void encode_eca(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor x = nchw(need(a, 0));
  const DTensor& w = need(a, 1);
  const int64_t B = x.dims[0], C = x.dims[1], K = w.numel();
  const int64_t pad = ir::eca_pad(k.attrs, K);
  check_loop(k, K, "ECA taps");
  const DTensor pooled = f32_scratch(env, {B, C, 1, 1}), s = f32_scratch(env, {B, C});
  reduce_into(out, x, pooled, true, true, true, a.precision, env, k.name + ".pool");
  Dispatch d = new_dispatch("eca", a.precision, k.name + ".weights");
  const auto al = env.align();
  d.bind(0, s, al, true);
  d.bind(1, pooled, al);
  d.bind(2, w, al);
  d.params.set_i(shaders::kPiEcaShape, int32_t(B), int32_t(C), int32_t(K), int32_t(pad));
  d.set_local(64, 1, 1);
  d.groups = {div_up(C, 64), uint32_t(B), 1};
  out.push_back(std::move(d));
  out.push_back(chanscale(x, nchw(a.out), s, 0, a.precision, env, k.name + ".scale"));
}

void encode_se(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor x = nchw(need(a, 0));
  const int64_t B = x.dims[0], C = x.dims[1], S = need(a, 1).numel() / C;
  if (S > 1024) unsupported(k, "SqueezeExcite with more than 1024 squeeze channels");
  check_loop(k, (S + 63) / 64 * C + (C + 63) / 64 * S, "SqueezeExcite hidden and gate");
  const DTensor pooled = f32_scratch(env, {B, C, 1, 1}), s = f32_scratch(env, {B, C});
  reduce_into(out, x, pooled, true, true, true, a.precision, env, k.name + ".pool");
  Dispatch d = new_dispatch("se", a.precision, k.name + ".weights");
  const auto al = env.align();
  d.bind(0, s, al, true);
  d.bind(1, pooled, al);
  for (uint32_t i = 1; i <= 4; ++i) d.bind(1 + i, need(a, i), al);
  d.set_spec(shaders::kSpecActivation, int32_t(ir::activation_attr(ir::OpType::SqueezeExcite, k.attrs, "activation")));
  d.set_spec(shaders::kSpecSeGate, int32_t(ir::activation_attr(ir::OpType::SqueezeExcite, k.attrs, "gate")));
  d.params.set_i(shaders::kPiSeShape, int32_t(B), int32_t(C), int32_t(S));
  d.params.set_f(shaders::kPfAct, ir::attr_float(ir::OpType::SqueezeExcite, k.attrs, "alpha"),
                 ir::attr_float(ir::OpType::SqueezeExcite, k.attrs, "beta"));
  d.set_local(64, 1, 1);
  d.groups = {uint32_t(B), 1, 1};
  out.push_back(std::move(d));
  out.push_back(chanscale(x, nchw(a.out), s, 0, a.precision, env, k.name + ".scale"));
}

void encode_coordatt(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = need(a, 0);
  if (x.rank != 4) unsupported(k, "CoordAttention of rank != 4");
  const int64_t B = x.dims[0], C = x.dims[1], H = x.dims[2], W = x.dims[3], P = H + W;
  const int64_t M = need(a, 1).numel() / C;
  check_loop(k, std::max(C, M), "CoordAttention hidden / maps");
  const auto al = env.align();
  const DTensor pooled = f32_scratch(env, {B, C, P});
  DTensor ph = pooled, pw = pooled;  // (n, c, h, 0) -> (nC + c)P + h ; (n, c, 0, w) -> (nC + c)P + H + w
  ph.dims = {B, C, H, 1};
  ph.st = {C * P, P, 1, 0};
  pw.dims = {B, C, 1, W};
  pw.st = {C * P, P, 0, 1};
  pw.byte_offset += VkDeviceSize(H) * 4;
  pw.extent -= VkDeviceSize(H) * 4;
  reduce_into(out, x, ph, false, true, true, a.precision, env, k.name + ".pool_w");
  reduce_into(out, x, pw, true, false, true, a.precision, env, k.name + ".pool_h");
  const int32_t act = int32_t(ir::activation_attr(ir::OpType::CoordAttention, k.attrs, "activation"));
  // Maps in scale4's texel layout when the apply can read texels (the layout is internal to this kernel).
  DTensor probe = a.out;
  const bool packed_maps = texel_input(x, a.precision, env.caps) && probe.packed && texel_compatible(probe) &&
                           (C % 4 == 0 || probe.owns_padding);
  const DTensor hid = f32_scratch(env, {B, M, P}), maps = f32_scratch(env, {B, packed_maps ? (C + 3) / 4 * 4 : C, P});
  for (int mode = 0; mode < 2; ++mode) {
    Dispatch d = new_dispatch("coordatt", a.precision, k.name + (mode ? ".maps" : ".hidden"));
    d.bind(0, mode ? maps : hid, al, true);
    d.bind(1, mode ? hid : pooled, al);
    d.bind(2, need(a, mode ? 3 : 1), al);
    d.bind(3, need(a, mode ? 4 : 2), al);
    if (mode) {
      d.bind(4, need(a, 5), al);
      d.bind(5, need(a, 6), al);
    }
    d.set_spec(shaders::kSpecActivation, act);
    d.set_spec(shaders::kSpecCoordAttMode, mode);
    if (mode) d.set_spec(shaders::kSpecCoordAttPackedMaps, packed_maps ? 1 : 0);
    d.params.set_i(shaders::kPiCoordAttShape, int32_t(B), int32_t(C), int32_t(M), int32_t(P));
    d.params.set_i(shaders::kPiCoordAttHw, int32_t(H), int32_t(W));
    d.set_local(64, 1, 1);
    d.groups = {div_up(P, 64), uint32_t(mode ? C : M), uint32_t(B)};
    out.push_back(std::move(d));
  }
  if (packed_maps && !texel_compatible(maps)) unsupported(k, "CoordAttention maps scratch is not texel-aligned");
  out.push_back(chanscale(x, a.out, maps, 1, a.precision, env, k.name + ".apply", packed_maps));
}

// A tensor of logical shape [B, D, rest...] as (B, D, h, w): rank 4 as is, rank 3 [B, D, N] as
// (B, D, 1, N), rank 2 [B, D] as (B, D, 1, 1). Any rank-4 [B, D, 1, 1] / [B, 1, D]-like q is flattened.
DTensor bd_view(DTensor t, int64_t B, int64_t D) {
  if (t.rank == 3) {
    t.dims = {t.dims[1], t.dims[2], 1, t.dims[3]};
    t.st = {t.st[1], t.st[2], 0, t.st[3]};
  } else if (t.rank == 2) {
    t.dims = {t.dims[2], t.dims[3], 1, 1};
    t.st = {t.st[2], t.st[3], 0, 0};
  }
  if (t.dims[0] != B || t.dims[1] != D) {  // e.g. q as [B, 1, D]: only a dense plain one is re-viewed
    if (!t.is_dense_plain() || t.numel() != B * D) fail(ErrorCategory::Unsupported, "tensor is not [B, D, ...]");
    t.dims = {B, D, 1, 1};
    t.st = {D, 1, 0, 0};
  }
  return t;
}

void encode_gqa(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor &q = need(a, 0), &kt = need(a, 1), &vt = need(a, 2);
  const int rk = kt.rank;
  const int64_t B = kt.dims[size_t(4 - rk)], D = kt.dims[size_t(5 - rk)], N = kt.numel() / (B * D);
  if (D > 512) unsupported(k, "global-query attention with more than 512 channels");
  if (rk < 3 || vt.dims != kt.dims || q.numel() != B * D || a.out.numel() != B * D) unsupported(k, "inconsistent q / K / V sizes");
  const uint32_t nt = 64, ch = 16 * nt, nwg = div_up(N, ch);
  // partials: q, the scores (D each), the weighted V over one chunk; combine: 2 + D / 64 sweeps of the partials
  check_loop(k, (D + nt - 1) / nt * (1 + ch) + ch / nt * D + 2 * 6, "global-query attention partials");
  check_loop(k, (2 + (D + 63) / 64) * int64_t(nwg), "global-query attention combine");
  DTensor qv, kv, vv, yv;
  try {
    qv = bd_view(q, B, D), kv = bd_view(kt, B, D), vv = bd_view(vt, B, D), yv = bd_view(a.out, B, D);
  } catch (const Error& e) {
    unsupported(k, e.message());
  }
  const DTensor part = f32_scratch(env, {B, int64_t(nwg), D + 2});
  const auto al = env.align();
  Dispatch d = new_dispatch("gqa", a.precision, k.name + ".partials");
  d.bind(0, part, al, true);
  d.bind(1, qv, al);
  d.bind(2, kv, al);
  d.bind(3, vv, al);
  d.params.set_i(shaders::kPiGqaShape, int32_t(B), int32_t(D), int32_t(N), int32_t(nwg));
  d.params.set_i(shaders::kPiGqaWidth, int32_t(kv.dims[3]));
  d.params.set_f(shaders::kPfGqaScale, ir::attr_float(k.attrs, "scale", 1.f, kernel_label(k)));
  d.set_local(nt, 1, 1);
  d.groups = {nwg, uint32_t(B), 1};
  out.push_back(std::move(d));
  Dispatch c = new_dispatch("gqa_combine", a.precision, k.name + ".combine");
  c.bind(0, yv, al, true);
  c.bind(1, part, al);
  c.params.set_i(shaders::kPiGqaShape, int32_t(B), int32_t(D), int32_t(N), int32_t(nwg));
  c.set_local(64, 1, 1);
  c.groups = {uint32_t(B), 1, 1};
  out.push_back(std::move(c));
}

}  // namespace vilrt::vk
