// Plan helpers (layouts, strides, weights) and the semantic verifier.
#include <algorithm>
#include <cstring>
#include <set>

#include "vilrt/plan/half.h"
#include "vilrt/plan/plan.h"
#include "vilrt/error.h"

namespace vilrt::plan {

const char* to_string(DType d) { return d == DType::F16 ? "f16" : "f32"; }
const char* to_string(Layout l) { return l == Layout::NC4HW4 ? "nc4hw4" : "plain"; }
const char* to_string(Backend b) { return b == Backend::Vulkan ? "vulkan" : "cpu"; }
const char* to_string(Activation a) {
  switch (a) {
    case Activation::None: return "none";
    case Activation::Relu: return "relu";
    case Activation::HardSwish: return "hardswish";
    case Activation::HardSigmoid: return "hardsigmoid";
    case Activation::Sigmoid: return "sigmoid";
    case Activation::Gelu: return "gelu";
    case Activation::GeluTanh: return "gelu_tanh";
  }
  return "?";
}
const char* activation_ir_name(Activation a) { return to_string(a); }

Activation activation_from_name(const std::string& n) {
  for (int i = 0; i <= int(Activation::GeluTanh); ++i)
    if (n == to_string(Activation(i))) return Activation(i);
  fail(ErrorCategory::InvalidModel, "unknown activation '{}'", n);
}

size_t dtype_size(DType d) { return d == DType::F16 ? 2 : 4; }

std::vector<int64_t> dense_strides(Layout layout, const Shape& s) {
  if (layout == Layout::NC4HW4) {
    if (s.size() != 4) fail(ErrorCategory::Internal, "NC4HW4 needs rank 4, shape {}", shape_str(s));
    const int64_t c4 = (s[1] + 3) / 4;
    return {c4 * s[2] * s[3] * 4, s[2] * s[3] * 4, s[3] * 4, 4};
  }
  std::vector<int64_t> st(s.size(), 1);
  for (int64_t i = int64_t(s.size()) - 2; i >= 0; --i) st[size_t(i)] = st[size_t(i + 1)] * s[size_t(i + 1)];
  return st;
}

int64_t dense_elements(Layout layout, const Shape& s) {
  if (layout == Layout::NC4HW4) return s.at(0) * ((s.at(1) + 3) / 4) * 4 * s.at(2) * s.at(3);
  return numel(s);
}

int64_t Binding::position(const std::vector<int64_t>& idx) const {
  if (layout == Layout::NC4HW4)
    return idx[0] * strides[0] + (idx[1] / 4) * strides[1] + idx[2] * strides[2] + idx[3] * strides[3] + idx[1] % 4;
  int64_t p = 0;
  for (size_t i = 0; i < idx.size(); ++i) p += idx[i] * strides[i];
  return p;
}

uint64_t Binding::span_bytes() const {
  if (numel(shape) == 0) return 0;
  std::vector<int64_t> last(shape.size());
  for (size_t i = 0; i < shape.size(); ++i) last[i] = shape[i] - 1;
  int64_t p = position(last);
  if (layout == Layout::NC4HW4) p += 3 - (shape[1] - 1) % 4;  // padding lanes of the last block
  return uint64_t(p + 1) * dtype_size(dtype);
}

Tensor Plan::weight(uint32_t index) const {
  const WeightRef& r = weight_refs.at(index);
  Tensor t(r.shape);
  const uint8_t* src = weights.data() + r.offset;
  if (r.dtype == DType::F32) {
    std::memcpy(t.data.data(), src, t.data.size() * 4);
  } else {
    for (size_t i = 0; i < t.data.size(); ++i) {
      uint16_t h;
      std::memcpy(&h, src + 2 * i, 2);
      t.data[i] = half_to_float(h);
    }
  }
  return t;
}

namespace {

[[noreturn]] void bad(const std::string& msg) { throw Error(ErrorCategory::InvalidModel, "plan semantic check failed: " + msg); }

void check_binding(const Plan& p, size_t i) {
  const Binding& b = p.bindings[i];
  const auto ctx = [&] { return fmt::format("binding {} '{}'", i, b.name); };
  for (int64_t d : b.shape)
    if (d < 1) bad(fmt::format("{}: invalid shape {}", ctx(), shape_str(b.shape)));
  if (b.layout == Layout::NC4HW4 && b.shape.size() != 4) bad(fmt::format("{}: NC4HW4 layout with rank {}", ctx(), b.shape.size()));
  const size_t nstr = b.shape.size();
  if (b.strides.size() != nstr) bad(fmt::format("{}: {} strides for rank {}", ctx(), b.strides.size(), nstr));
  for (int64_t s : b.strides)
    if (s < 0) bad(fmt::format("{}: negative stride", ctx()));
  if (b.offset % dtype_size(b.dtype)) bad(fmt::format("{}: offset {} is not aligned to its element size", ctx(), b.offset));
  const uint64_t span = b.span_bytes();
  if (b.extent != span) bad(fmt::format("{}: extent {} bytes, shape/strides span {} bytes", ctx(), b.extent, span));
  if (b.offset > p.memory.arena_bytes || b.extent > p.memory.arena_bytes - b.offset)
    bad(fmt::format("{}: bytes [{}, {}) lie outside the arena of {} bytes", ctx(), b.offset, b.offset + b.extent,
                    p.memory.arena_bytes));
  if (b.buffer < 0 || size_t(b.buffer) >= p.memory.buffers.size())
    bad(fmt::format("{}: buffer {} does not exist ({} buffers)", ctx(), b.buffer, p.memory.buffers.size()));
  const Buffer& buf = p.memory.buffers[size_t(b.buffer)];
  if (b.offset < buf.offset || b.offset + b.extent > buf.offset + buf.size)
    bad(fmt::format("{}: bytes [{}, {}) lie outside its buffer {} [{}, {})", ctx(), b.offset, b.offset + b.extent, b.buffer,
                    buf.offset, buf.offset + buf.size));
  if (b.view_of >= 0) {
    if (size_t(b.view_of) >= p.bindings.size() || size_t(b.view_of) == i)
      bad(fmt::format("{}: view_of {} is not another binding", ctx(), b.view_of));
    const Binding& parent = p.bindings[size_t(b.view_of)];
    if (parent.buffer != b.buffer) bad(fmt::format("{}: is a view of binding {} in another buffer", ctx(), b.view_of));
    if (parent.dtype != b.dtype) bad(fmt::format("{}: dtype {} differs from its parent's {}", ctx(), to_string(b.dtype), to_string(parent.dtype)));
    if (b.offset < parent.offset || b.offset + b.extent > parent.offset + parent.extent)
      bad(fmt::format("{}: view bytes [{}, {}) lie outside its parent binding {}", ctx(), b.offset, b.offset + b.extent, b.view_of));
  }
}

void check_io(const Plan& p, const IoTensor& t, const char* what) {
  if (t.binding >= p.bindings.size()) bad(fmt::format("{} '{}': binding {} does not exist", what, t.name, t.binding));
  const Binding& b = p.bindings[t.binding];
  if (b.shape != t.shape) bad(fmt::format("{} '{}': shape {} differs from its binding's {}", what, t.name, shape_str(t.shape), shape_str(b.shape)));
  if (b.dtype != DType::F32 || b.layout != Layout::Plain || !b.is_dense())
    bad(fmt::format("{} '{}': binding must be dense plain f32", what, t.name));
  if (!t.mean.empty() && t.mean.size() != t.std.size()) bad(fmt::format("{} '{}': {} means but {} stds", what, t.name, t.mean.size(), t.std.size()));
}

}  // namespace

void verify(const Plan& p) {
  if (p.format_version > kFormatVersion)
    bad(fmt::format("format version {} is newer than this build supports ({})", p.format_version, kFormatVersion));
  if (p.format_version < 1) bad(fmt::format("format version {} is not supported", p.format_version));
  if (p.memory.alignment == 0 || (p.memory.alignment & (p.memory.alignment - 1)))
    bad(fmt::format("arena alignment {} is not a power of two", p.memory.alignment));
  for (size_t i = 0; i < p.memory.buffers.size(); ++i) {
    const Buffer& b = p.memory.buffers[i];
    if (b.offset % p.memory.alignment) bad(fmt::format("buffer {}: offset {} is not {}-byte aligned", i, b.offset, p.memory.alignment));
    if (b.offset > p.memory.arena_bytes || b.size > p.memory.arena_bytes - b.offset)
      bad(fmt::format("buffer {}: bytes [{}, {}) lie outside the arena of {} bytes", i, b.offset, b.offset + b.size, p.memory.arena_bytes));
  }
  for (size_t i = 0; i < p.bindings.size(); ++i) check_binding(p, i);
  for (size_t i = 0; i < p.weight_refs.size(); ++i) {
    const WeightRef& w = p.weight_refs[i];
    for (int64_t d : w.shape)
      if (d < 0) bad(fmt::format("weight {} '{}': invalid shape {}", i, w.name, shape_str(w.shape)));
    const uint64_t want = uint64_t(numel(w.shape)) * dtype_size(w.dtype);
    if (w.size != want)
      bad(fmt::format("weight {} '{}': {} bytes, shape {} of {} needs {}", i, w.name, w.size, shape_str(w.shape), to_string(w.dtype), want));
    if (w.offset % kWeightAlignment) bad(fmt::format("weight {} '{}': offset {} is not 16-byte aligned", i, w.name, w.offset));
    if (w.offset > p.weights.size() || w.size > p.weights.size() - w.offset)
      bad(fmt::format("weight {} '{}': bytes [{}, {}) lie outside the {}-byte weight blob", i, w.name, w.offset, w.offset + w.size, p.weights.size()));
  }
  for (size_t k = 0; k < p.kernels.size(); ++k) {
    const Kernel& kn = p.kernels[k];
    const auto ctx = [&] { return fmt::format("kernel {} '{}'", k, kn.name); };
    if (size_t(kn.kind) >= size_t(KernelKind::kCount)) bad(fmt::format("{}: unknown kernel kind #{}", ctx(), unsigned(kn.kind)));
    const auto& info = kernel_kind_info(kn.kind);
    if (info.op) {
      const auto& s = ir::op_schema(*info.op);
      if (int(kn.operands.size()) < s.min_inputs || int(kn.operands.size()) > s.max_inputs)
        bad(fmt::format("{} ({}): {} operands, {} takes {}..{}", ctx(), info.name, kn.operands.size(), s.name, s.min_inputs, s.max_inputs));
    } else if (kn.operands.size() != 1) {
      bad(fmt::format("{} ({}): {} operands, expected 1", ctx(), info.name, kn.operands.size()));
    }
    for (size_t j = 0; j < kn.operands.size(); ++j) {
      const Operand& o = kn.operands[j];
      if (o.type == Operand::Type::Binding && o.index >= p.bindings.size())
        bad(fmt::format("{}: operand {} names binding {} of {}", ctx(), j, o.index, p.bindings.size()));
      if (o.type == Operand::Type::Weight && o.index >= p.weight_refs.size())
        bad(fmt::format("{}: operand {} names weight {} of {}", ctx(), j, o.index, p.weight_refs.size()));
      if (uint8_t(o.type) > 2) bad(fmt::format("{}: operand {} has an unknown type", ctx(), j));
    }
    if (kn.outputs.size() != 1) bad(fmt::format("{}: {} outputs, expected 1", ctx(), kn.outputs.size()));
    for (uint32_t o : kn.outputs)
      if (o >= p.bindings.size()) bad(fmt::format("{}: output binding {} of {}", ctx(), o, p.bindings.size()));
    if (is_conv_kind(kn.kind)) {
      const auto& c = kn.conv;
      if (!kn.has_conv || c.kernel_h < 1 || c.kernel_w < 1 || c.stride_h < 1 || c.stride_w < 1 || c.groups < 1 ||
          c.dilation_h < 1 || c.dilation_w < 1 || c.pad_top < 0 || c.pad_left < 0 || c.pad_bottom < 0 || c.pad_right < 0)
        bad(fmt::format("{}: invalid conv parameters", ctx()));
    }
  }
  for (const auto& t : p.inputs) check_io(p, t, "input");
  for (const auto& t : p.outputs) check_io(p, t, "output");
  if (p.outputs.empty()) bad("the plan has no outputs");
}

}  // namespace vilrt::plan
