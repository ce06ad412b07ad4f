#include "vilrt/vulkan/node_runner.h"

#include <cstring>

#include "vilrt/compiler/half.h"
#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

void pack_tensor(const Tensor& t, plan::DType dt, uint8_t* dst) {
  if (dt == plan::DType::F32) {
    std::memcpy(dst, t.data.data(), t.data.size() * 4);
    return;
  }
  auto* h = reinterpret_cast<uint16_t*>(dst);
  for (size_t i = 0; i < t.data.size(); ++i) h[i] = plan::float_to_half(t.data[i]);
}

Tensor unpack_tensor(const uint8_t* src, plan::DType dt, const Shape& shape) {
  Tensor t(shape);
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
    k.epilogue.activation = plan::activation_from_name(n.attr_string("activation", "none"));
    k.epilogue.alpha = n.attr_float("alpha", 0.2f);
    k.epilogue.beta = n.attr_float("beta", 0.5f);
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
                       shaders::Precision precision, bool timestamps)
    : dev_(std::move(dev)) {
  kernel_ = kernel_from_node(n, inputs);
  std::vector<std::optional<Shape>> shapes;
  for (const Tensor* t : inputs) shapes.push_back(t ? std::optional<Shape>(t->shape) : std::nullopt);
  out_shape_ = ir::op_schema(n.op).infer(n, shapes).at(0);
  dtype_ = storage_of(precision);
  auto& al = dev_->allocator();
  std::vector<Step> steps;
  KernelArgs args{kernel_, precision, {}, {}};
  auto device_tensor = [&](const Shape& s, const Tensor* host, Allocation& a) {
    const size_t bytes = size_t(numel(s)) * plan::dtype_size(dtype_);
    a = al.allocate(bytes, MemoryUsage::Device);
    if (host) {
      if (a.mapped) {
        pack_tensor(*host, dtype_, a.mapped);
        al.flush(a);
      } else {
        Allocation st = al.allocate(bytes, MemoryUsage::Upload);
        pack_tensor(*host, dtype_, st.mapped);
        al.flush(st);
        steps.push_back(CopyStep{{st.buffer, st.offset, bytes}, {a.buffer, a.offset, bytes}, "upload"});
        stage_.push_back(st);
      }
    }
    return dense_tensor(a.buffer, a.offset, s, dtype_);
  };
  for (const Tensor* t : inputs) {
    if (!t) { args.in.emplace_back(std::nullopt); continue; }
    Allocation a;
    args.in.emplace_back(device_tensor(t->shape, t, a));
    allocs_.push_back(a);
  }
  args.out = device_tensor(out_shape_, nullptr, out_);
  EncodeEnv env{dev_->caps(), [&](const Shape& s, plan::DType dt) {
                  Allocation a = al.allocate(size_t(numel(s)) * plan::dtype_size(dt), MemoryUsage::Device);
                  allocs_.push_back(a);
                  return dense_tensor(a.buffer, a.offset, s, dt);
                }};
  for (auto& d : encode_kernel(args, env)) steps.emplace_back(std::move(d));
  if (!out_.mapped) {
    const size_t bytes = size_t(numel(out_shape_)) * plan::dtype_size(dtype_);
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
  return unpack_tensor(src.mapped, dtype_, out_shape_);
}

}  // namespace vilrt::vk
