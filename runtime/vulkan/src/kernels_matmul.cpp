// Gemm / MatMul (small, batched) and Resize.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

void encode_matmul(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  if (a.in.size() < 2 || !a.in[0] || !a.in[1]) unsupported(k, "matmul without two inputs");
  DTensor A = *a.in[0], B = *a.in[1], Y = a.out;
  if (A.packed || B.packed || Y.packed) unsupported(k, "matmul of packed tensors");
  float alpha = 1.f, beta = 1.f;
  const DTensor* Cp = nullptr;
  int64_t M, N, K, batch = 1;
  if (k.kind == plan::KernelKind::Gemm) {
    if (A.rank != 2 || B.rank != 2) unsupported(k, "Gemm of rank != 2");
    if (ir::attr_int(k.attrs, "transA", 0, kernel_label(k))) std::swap(A.dims[2], A.dims[3]), std::swap(A.st[2], A.st[3]);
    if (ir::attr_int(k.attrs, "transB", 0, kernel_label(k))) std::swap(B.dims[2], B.dims[3]), std::swap(B.st[2], B.st[3]);
    alpha = ir::attr_float(k.attrs, "alpha", 1.f, kernel_label(k));
    beta = ir::attr_float(k.attrs, "beta", 1.f, kernel_label(k));
    M = A.dims[2], K = A.dims[3], N = B.dims[3];
    if (a.in.size() > 2 && a.in[2]) Cp = &*a.in[2];
  } else {
    if (A.rank == 1 || B.rank == 1 || A.rank > 3 || B.rank > 3) unsupported(k, "MatMul of rank 1 or > 3");
    M = A.dims[2], K = A.dims[3], N = B.dims[3];
    batch = Y.dims[1];
    if (A.dims[1] == 1) A.st[1] = 0;
    if (B.dims[1] == 1) B.st[1] = 0;
  }
  if (M > INT32_MAX || N > INT32_MAX || K > INT32_MAX || batch > INT32_MAX) unsupported(k, "matmul extent beyond int32");
  // K beyond one invocation's loop budget (e.g. attn [1, 119808] x V [119808, C]): pass 1 sums K in
  // chunks of kChunk (one invocation per output element and chunk: more parallel too), pass 2 adds
  // the chunks' partials.
  constexpr int64_t kChunk = 4096;
  const bool split = K > kMaxInvocationLoop;
  const int64_t chunks = split ? (K + kChunk - 1) / kChunk : 1;
  check_loop(k, chunks, "matmul partial sums");
  if (split && chunks * batch * M * N > INT32_MAX) unsupported(k, "matmul partials beyond int32 elements");
  const auto al = env.align();
  const DTensor P = split ? env.scratch({chunks * batch * M * N}, plan::DType::F32) : DTensor{};
  for (int pass = split ? 1 : 0; pass <= (split ? 2 : 0); ++pass) {
    Dispatch d = new_dispatch("matmul", a.precision, pass == 1 ? k.name + ".partials" : k.name);
    d.set_spec(shaders::kSpecMatmulPass, pass);
    if (pass != 1) d.bind(0, Y, al, true);
    if (pass != 2) d.bind(1, A, al), d.bind(2, B, al);
    if (Cp && pass != 1) d.bind(3, Cp->broadcast_to(Y.dims), al);
    if (split) d.bind(4, P, al, pass == 1);
    d.params.set_i(shaders::kPiMatmulShape, int32_t(batch), int32_t(M), int32_t(N), int32_t(K));
    d.params.set_i(shaders::kPiMatmulHasC, Cp ? 1 : 0);
    d.params.set_i(shaders::kPiMatmulSplit, int32_t(kChunk), int32_t(chunks));
    d.params.set_f(shaders::kPfGemm, alpha, beta);
    d.set_local(64, 1, 1);
    d.groups = {div_up(N, 64), uint32_t(M), uint32_t(pass == 1 ? batch * chunks : batch)};
    out.push_back(std::move(d));
  }
}

void encode_resize(const KernelArgs& a, EncodeEnv& env, std::vector<Dispatch>& out) {
  const plan::Kernel& k = a.k;
  const DTensor& x = *a.in.at(0);
  if (x.rank != 4) unsupported(k, "Resize of rank != 4");
  const std::string owner = kernel_label(k);
  const std::string mode = ir::attr_string(k.attrs, "mode", "linear", owner);
  const std::string ct = ir::attr_string(k.attrs, "coordinate_transformation_mode", "half_pixel", owner);
  const std::string nm = ir::attr_string(k.attrs, "nearest_mode", "round_prefer_floor", owner);
  int m = mode == "linear" ? 0 : mode == "nearest" ? 1 : -1;
  int c = ct == "half_pixel" ? 0 : ct == "pytorch_half_pixel" ? 1 : ct == "align_corners" ? 2 : ct == "asymmetric" ? 3 : -1;
  int r = nm == "round_prefer_floor" ? 0 : nm == "round_prefer_ceil" ? 1 : nm == "floor" ? 2 : nm == "ceil" ? 3 : -1;
  if (m < 0 || c < 0 || r < 0) unsupported(k, fmt::format("Resize mode '{}' / '{}' / '{}'", mode, ct, nm));
  const auto sc = ir::attr_floats(k.attrs, "scales", {}, owner);
  const int64_t H = x.dims[2], W = x.dims[3], OH = a.out.dims[2], OW = a.out.dims[3];
  Dispatch d = new_dispatch("resize", a.precision, k.name);
  const auto al = env.align();
  const bool tex_out = texel_output(a.out, a.precision, env.caps) && texel_operand(x, a.out);
  // X read as texels, Y of any layout (same dtype) written element by element.
  const bool tex_in = !tex_out && texel_readable(x, env.caps) && x.dtype == a.out.dtype && x.dims[1] == a.out.dims[1];
  const bool tex = tex_out || tex_in;
  d.bind(0, a.out, al, true);
  if (tex) d.bind_texel(1, x); else d.bind(1, x, al);
  d.set_spec(shaders::kSpecResizeTex, tex_out ? 1 : tex_in ? 2 : 0);
  d.set_spec(shaders::kSpecResizeMode, m);
  d.set_spec(shaders::kSpecResizeCoord, c);
  d.set_spec(shaders::kSpecResizeNearest, r);
  d.params.set_i(shaders::kPiDims, int32_t(x.dims[0]), int32_t(x.dims[1]), int32_t(x.dims[2]), int32_t(x.dims[3]));
  d.params.set_i(shaders::kPiResizeOut, int32_t(OH), int32_t(OW));
  d.params.set_f(shaders::kPfResizeScale, sc.size() == 4 ? sc[2] : float(double(OH) / double(H)),
                 sc.size() == 4 ? sc[3] : float(double(OW) / double(W)));
  if (tex) {
    const uint32_t l = env.caps.is_cpu() ? 8 : 64;
    d.set_local(l, 1, 1);
    d.groups = {div_up(x.dims[0] * ((x.dims[1] + 3) / 4) * OH * OW, l), 1, 1};
  } else {
    d.set_local(64, 1, 1);
    d.groups = {div_up(OW, 64), uint32_t(OH), uint32_t(x.dims[0] * x.dims[1])};
  }
  out.push_back(std::move(d));
}

}  // namespace vilrt::vk
