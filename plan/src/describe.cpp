// `vilrt inspect FILE.plan`: a readable listing of a plan.
#include <map>

#include <fmt/format.h>

#include "vilrt/plan/plan.h"

namespace vilrt::plan {
namespace {

std::string mb(uint64_t bytes) { return fmt::format("{:.2f} MB", double(bytes) / (1024.0 * 1024.0)); }

std::string binding_str(const Plan& p, uint32_t i) {
  const Binding& b = p.bindings[i];
  std::string s = fmt::format("#{} {} {} {} @{}", i, shape_str(b.shape), to_string(b.dtype), to_string(b.layout), b.offset);
  if (b.view_of >= 0) s += fmt::format(" view_of #{}", b.view_of);
  if (!b.is_dense()) {
    std::string st;
    for (int64_t x : b.strides) st += (st.empty() ? "" : ",") + std::to_string(x);
    s += " strides[" + st + "]";
  }
  return s;
}

}  // namespace

std::string describe_plan(const Plan& p) {
  std::string o;
  o += fmt::format("plan format {}  compiler {}  model '{}' hash {:016x}\n", p.format_version, p.compiler_version, p.model_name, p.model_hash);
  o += fmt::format("backend {}  precision {}  fp16 {}  features: fp16_storage={} fp16_arithmetic={} subgroup_size={}\n",
                   to_string(p.backend), precision_name(p), p.fp16 ? "on" : "off", p.features.fp16_storage, p.features.fp16_arithmetic, p.features.subgroup_size);
  for (const auto& t : p.inputs) {
    o += fmt::format("input  '{}' {} {} -> binding #{}", t.name, shape_str(t.shape), to_string(t.dtype), t.binding);
    if (!t.mean.empty()) {
      std::string m, s;
      for (size_t i = 0; i < t.mean.size(); ++i) {
        m += fmt::format("{}{:g}", i ? "," : "", t.mean[i]);
        s += fmt::format("{}{:g}", i ? "," : "", t.std[i]);
      }
      o += fmt::format("  mean [{}] std [{}]", m, s);
    }
    if (!t.description.empty()) o += "  (" + t.description + ")";
    o += "\n";
  }
  for (const auto& t : p.outputs)
    o += fmt::format("output '{}' {} {} <- binding #{}{}\n", t.name, shape_str(t.shape), to_string(t.dtype), t.binding,
                     t.description.empty() ? "" : "  (" + t.description + ")");
  uint64_t f16 = 0, f32 = 0;
  for (const auto& w : p.weight_refs) (w.dtype == DType::F16 ? f16 : f32) += w.size;
  o += fmt::format("weights: {} tensors, {} ({} f16, {} f32)\n", p.weight_refs.size(), mb(p.weights.size()), mb(f16), mb(f32));
  o += fmt::format("arena: {} peak ({} bytes, alignment {}), {} without reuse, {} buffers, {} bindings\n", mb(p.memory.arena_bytes),
                   p.memory.arena_bytes, p.memory.alignment, mb(p.memory.no_reuse_bytes), p.memory.buffers.size(), p.bindings.size());
  std::map<std::string, int> kinds;
  for (const auto& k : p.kernels) ++kinds[kernel_kind_name(k.kind)];
  o += fmt::format("kernels: {}", p.kernels.size());
  for (const auto& [k, n] : kinds) o += fmt::format("  {} {}", k, n);
  o += "\n";
  if (p.bf16) {
    int convs = 0, dots = 0;
    for (const auto& k : p.kernels) {
      convs += is_conv_kind(k.kind) && k.kind != KernelKind::ConvDepthwise;
      dots += k.bf16;
    }
    o += fmt::format("bf16 dot products allowed on {} of {} dense convs (bf16-dot below)\n", dots, convs);
  }
  for (size_t i = 0; i < p.kernels.size(); ++i) {
    const Kernel& k = p.kernels[i];
    o += fmt::format("[{:4}] {:<20} {:<40} {}", i, kernel_kind_name(k.kind), k.name, to_string(k.storage));
    if (!k.fp32_reason.empty()) o += " (fp32: " + k.fp32_reason + ")";
    if (k.bf16) o += " bf16-dot";
    if (k.has_conv) {
      const auto& c = k.conv;
      o += fmt::format("  k{}x{} s{}x{} p{},{},{},{} g{} act={}", c.kernel_h, c.kernel_w, c.stride_h, c.stride_w, c.pad_top,
                       c.pad_left, c.pad_bottom, c.pad_right, c.groups, to_string(k.epilogue.activation));
      if (k.epilogue.has_blend) o += " +blend";
      if (k.epilogue.has_residual) o += " +residual";
    }
    o += "\n";
    for (size_t j = 0; j < k.operands.size(); ++j) {
      const Operand& op = k.operands[j];
      if (op.type == Operand::Type::Binding) o += "         in  " + binding_str(p, op.index) + "\n";
      else if (op.type == Operand::Type::Weight) {
        const WeightRef& w = p.weight_refs[op.index];
        o += fmt::format("         w   '{}' {} {} @{}\n", w.name, shape_str(w.shape), to_string(w.dtype), w.offset);
      }
    }
    for (uint32_t out : k.outputs) o += "         out " + binding_str(p, out) + "\n";
  }
  return o;
}

}  // namespace vilrt::plan
