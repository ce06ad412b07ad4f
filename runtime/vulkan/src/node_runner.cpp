#include "vilrt/vulkan/node_runner.h"

#include <cstring>

#include "vilrt/plan/half.h"
#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {
void put(uint8_t* dst, size_t i, plan::DType dt, float v) {
  if (dt == plan::DType::F32) std::memcpy(dst + 4 * i, &v, 4);
  else { const uint16_t h = plan::float_to_half(v); std::memcpy(dst + 2 * i, &h, 2); }
}
float get(const uint8_t* src, size_t i, plan::DType dt) {
  if (dt == plan::DType::F32) { float f; std::memcpy(&f, src + 4 * i, 4); return f; }
  uint16_t h;
  std::memcpy(&h, src + 2 * i, 2);
  return plan::half_to_float(h);
}
size_t packed_pos(const Shape& s, int64_t n, int64_t c, int64_t h, int64_t w) {
  const auto st = plan::dense_strides(plan::Layout::NC4HW4, s);
  return size_t(n * st[0] + (c / 4) * st[1] + h * st[2] + w * st[3] + c % 4);
}
}  // namespace

bool packable_operand(plan::KernelKind kind, size_t i) {
  using K = plan::KernelKind;
  if (plan::is_conv_kind(kind)) return i == 0 || i >= 3;
  switch (kind) {
    case K::Gemm: case K::MatMul: case K::LayerNorm: case K::Softmax: case K::Slice: case K::Transpose: case K::Copy: return false;
    case K::BatchNorm: case K::SqueezeExcite: case K::Eca: case K::CoordAttention: return i == 0;
    default: return true;
  }
}

void pack_tensor(const Tensor& t, plan::DType dt, uint8_t* dst, plan::Layout layout) {
  if (layout == plan::Layout::NC4HW4 && t.rank() == 4) {
    const size_t total = size_t(plan::dense_elements(layout, t.shape));
    for (size_t i = 0; i < total; ++i) put(dst, i, dt, 0.f);
    const int64_t N = t.dim(0), C = t.dim(1), H = t.dim(2), W = t.dim(3);
    for (int64_t n = 0; n < N; ++n)
      for (int64_t c = 0; c < C; ++c)
        for (int64_t h = 0; h < H; ++h)
          for (int64_t w = 0; w < W; ++w) put(dst, packed_pos(t.shape, n, c, h, w), dt, t.data[size_t(((n * C + c) * H + h) * W + w)]);
    return;
  }
  if (dt == plan::DType::F32) {
    std::memcpy(dst, t.data.data(), t.data.size() * 4);
    return;
  }
  auto* h = reinterpret_cast<uint16_t*>(dst);
  for (size_t i = 0; i < t.data.size(); ++i) h[i] = plan::float_to_half(t.data[i]);
}

Tensor unpack_tensor(const uint8_t* src, plan::DType dt, const Shape& shape, plan::Layout layout) {
  Tensor t(shape);
  if (layout == plan::Layout::NC4HW4 && shape.size() == 4) {
    const int64_t N = shape[0], C = shape[1], H = shape[2], W = shape[3];
    for (int64_t n = 0; n < N; ++n)
      for (int64_t c = 0; c < C; ++c)
        for (int64_t h = 0; h < H; ++h)
          for (int64_t w = 0; w < W; ++w) t.data[size_t(((n * C + c) * H + h) * W + w)] = get(src, packed_pos(shape, n, c, h, w), dt);
    return t;
  }
  if (dt == plan::DType::F32) {
    std::memcpy(t.data.data(), src, t.data.size() * 4);
    return t;
  }
  const auto* h = reinterpret_cast<const uint16_t*>(src);
  for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = plan::half_to_float(h[i]);
  return t;
}

plan::Kernel kernel_from_node(const ir::Node& n, const std::vector<const Tensor*>& in) {
  using K = plan::KernelKind;
  plan::Kernel k;
  k.name = n.name;
  k.attrs = n.attrs;
  if (n.op == ir::OpType::Conv || n.op == ir::OpType::FusedConv) {
    const Tensor& x = *in.at(0);
    const Tensor& w = *in.at(1);
    const bool one_d = x.rank() == 3;
    const auto st = n.attr_ints("strides", {1, 1}), dl = n.attr_ints("dilations", {1, 1});
    const auto pd = n.attr_ints("pads", std::vector<int64_t>(one_d ? 2 : 4, 0));
    k.has_conv = true;
    auto& c = k.conv;
    c.groups = int32_t(n.attr_int("group", 1));
    c.kernel_h = one_d ? 1 : int32_t(w.dim(2));
    c.kernel_w = int32_t(w.dim(-1));
    c.stride_h = one_d ? 1 : int32_t(st[0]);
    c.stride_w = int32_t(st.back());
    c.dilation_h = one_d ? 1 : int32_t(dl[0]);
    c.dilation_w = int32_t(dl.back());
    if (one_d) {
      c.pad_left = int32_t(pd[0]);
      c.pad_right = int32_t(pd[1]);
    } else {
      c.pad_top = int32_t(pd[0]);
      c.pad_left = int32_t(pd[1]);
      c.pad_bottom = int32_t(pd[2]);
      c.pad_right = int32_t(pd[3]);
    }
    k.epilogue.activation = ir::activation_attr(ir::OpType::FusedConv, n.attrs, "activation");
    k.epilogue.alpha = ir::attr_float(ir::OpType::FusedConv, n.attrs, "alpha");
    k.epilogue.beta = ir::attr_float(ir::OpType::FusedConv, n.attrs, "beta");
    k.epilogue.has_bias = in.size() > 2 && in[2];
    k.epilogue.has_residual = in.size() > 3 && in[3];
    k.epilogue.has_blend = in.size() > 5 && in[4] && in[5];
    const int64_t C = x.dim(1), OC = w.dim(0);
    if (one_d) k.kind = K::Conv1d;
    else if (c.groups == C && c.groups == OC && c.groups > 1) k.kind = K::ConvDepthwise;
    else if (c.kernel_h == 1 && c.kernel_w == 1 && c.stride_h == 1 && c.stride_w == 1 && c.groups == 1 && pd == std::vector<int64_t>(4, 0))
      k.kind = K::ConvPointwise;
    else k.kind = K::Conv2d;
    return k;
  }
  for (int i = 0; i < int(K::kCount); ++i) {
    const auto& info = plan::kernel_kind_info(K(i));
    if (info.op && *info.op == n.op && !plan::is_conv_kind(K(i))) {
      k.kind = K(i);
      return k;
    }
  }
  if (n.op == ir::OpType::Reshape || n.op == ir::OpType::Flatten || n.op == ir::OpType::Identity || n.op == ir::OpType::Dropout) {
    k.kind = K::Copy;
    return k;
  }
  fail(ErrorCategory::Unsupported, "node '{}': op {} has no plan kernel kind", n.name, ir::op_name(n.op));
}

NodeRunner::NodeRunner(std::shared_ptr<Device> dev, const ir::Node& n, const std::vector<const Tensor*>& inputs,
                       shaders::Precision precision, bool timestamps, plan::Layout layout)
    : dev_(std::move(dev)) {
  kernel_ = kernel_from_node(n, inputs);
  std::vector<std::optional<Shape>> shapes;
  for (const Tensor* t : inputs) shapes.push_back(t ? std::optional<Shape>(t->shape) : std::nullopt);
  out_shape_ = ir::op_schema(n.op).infer(n, shapes).at(0);
  dtype_ = storage_of(precision);
  auto& al = dev_->allocator();
  std::vector<Step> steps;
  KernelArgs args{kernel_, precision, {}, {}};
  auto device_tensor = [&](const Shape& s, const Tensor* host, Allocation& a, plan::Layout lay) {
    if (s.size() != 4) lay = plan::Layout::Plain;
    const size_t bytes = size_t(plan::dense_elements(lay, s)) * plan::dtype_size(dtype_);
    a = al.allocate(bytes, MemoryUsage::Device);
    if (host) {
      if (a.mapped) {
        pack_tensor(*host, dtype_, a.mapped, lay);
        al.flush(a);
      } else {
        Allocation st = al.allocate(bytes, MemoryUsage::Upload);
        pack_tensor(*host, dtype_, st.mapped, lay);
        al.flush(st);
        steps.push_back(CopyStep{{st.buffer, st.offset, bytes}, {a.buffer, a.offset, bytes}, "upload"});
        stage_.push_back(st);
      }
    }
    return dense_tensor(a.buffer, a.offset, s, dtype_, lay);
  };
  for (size_t i = 0; i < inputs.size(); ++i) {
    const Tensor* t = inputs[i];
    if (!t) { args.in.emplace_back(std::nullopt); continue; }
    Allocation a;
    args.in.emplace_back(device_tensor(t->shape, t, a, packable_operand(kernel_.kind, i) ? layout : plan::Layout::Plain));
    allocs_.push_back(a);
  }
  out_layout_ = packable_operand(kernel_.kind, 0) && out_shape_.size() == 4 ? layout : plan::Layout::Plain;
  args.out = device_tensor(out_shape_, nullptr, out_, out_layout_);
  // The weight in the packing the encoder picks for these views (as the backend uploads it).
  for (size_t i = 0; i < inputs.size(); ++i) {
    const WeightPack pack = inputs[i] ? weight_pack(args, i, dev_->caps()) : WeightPack::Dense;
    if (pack == WeightPack::Dense) continue;
    Tensor packed({packed_weight_elements(pack, inputs[i]->shape)});
    packed.data = pack_weight(pack, inputs[i]->shape, inputs[i]->data);
    Allocation a;
    args.in[i] = device_tensor(packed.shape, &packed, a, plan::Layout::Plain);
    allocs_.push_back(a);
  }
  EncodeEnv env{dev_->caps(), [&](const Shape& s, plan::DType dt) {
                  Allocation a = al.allocate(size_t(numel(s)) * plan::dtype_size(dt), MemoryUsage::Device);
                  allocs_.push_back(a);
                  return dense_tensor(a.buffer, a.offset, s, dt);
                }};
  for (auto& d : encode_kernel(args, env)) steps.emplace_back(std::move(d));
  if (!out_.mapped) {
    const size_t bytes = size_t(plan::dense_elements(out_layout_, out_shape_)) * plan::dtype_size(dtype_);
    out_stage_ = al.allocate(bytes, MemoryUsage::Readback);
    steps.push_back(CopyStep{{out_.buffer, out_.offset, bytes}, {out_stage_.buffer, out_stage_.offset, bytes}, "download"});
  }
  program_ = std::make_unique<Program>(dev_, std::move(steps), timestamps);
}

NodeRunner::~NodeRunner() {
  program_.reset();
  auto& al = dev_->allocator();
  for (auto& a : allocs_) al.release(a);
  for (auto& a : stage_) al.release(a);
  al.release(out_);
  al.release(out_stage_);
}

Tensor NodeRunner::run() {
  program_->run();
  const Allocation& src = out_stage_ ? out_stage_ : out_;
  dev_->allocator().invalidate(src);
  return unpack_tensor(src.mapped, dtype_, out_shape_, out_layout_);
}

}  // namespace vilrt::vk
