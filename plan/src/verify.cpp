// plan::verify: the semantic checks a plan passes before any backend reads it (plan.h states the
// contract: a plan verify() accepts never crashes the engine). Every number taken from the file is
// range-checked before it is used in arithmetic, and all products / sums are overflow-checked.
//
// Order: header fields and memory plan -> bindings (shape, strides, extent, buffer, views) ->
// weights -> kernels (kind, operands, attributes against the IR op table, shape inference on the
// operand shapes, typed conv/epilogue/spec constants/dispatch against the attributes) -> I/O ->
// dataflow (kernel order, graph inputs, live ranges, arena overlap).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"

namespace vilrt::plan {
namespace {

[[noreturn]] void bad(const std::string& msg) { throw Error(ErrorCategory::InvalidModel, "plan semantic check failed: " + msg); }

// Checked arithmetic: false on overflow.
bool mul(int64_t a, int64_t b, int64_t* r) { return !__builtin_mul_overflow(a, b, r); }
bool add(int64_t a, int64_t b, int64_t* r) { return !__builtin_add_overflow(a, b, r); }
bool addu(uint64_t a, uint64_t b, uint64_t* r) { return !__builtin_add_overflow(a, b, r); }

// Elements of `shape` (dims already checked >= 0), or nullopt past kMaxElements.
std::optional<int64_t> checked_numel(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s)
    if (!mul(n, d, &n) || n > kMaxElements) return std::nullopt;
  return n;
}

std::string ctx_binding(size_t i, const Binding& b) { return fmt::format("binding {} '{}'", i, b.name); }
std::string ctx_kernel(size_t k, const Kernel& kn) {
  const bool known = size_t(kn.kind) < size_t(KernelKind::kCount);
  return fmt::format("kernel {} '{}' ({})", k, kn.name, known ? kernel_kind_name(kn.kind) : "?");
}

void check_shape(const Shape& s, int64_t min_dim, const std::string& ctx) {
  if (s.size() > kMaxRank) bad(fmt::format("{}: rank {} exceeds the limit of {}", ctx, s.size(), kMaxRank));
  for (size_t i = 0; i < s.size(); ++i)
    if (s[i] < min_dim || s[i] > kMaxDim)
      bad(fmt::format("{}: shape dim {} = {} outside [{}, {}]", ctx, i, s[i], min_dim, kMaxDim));
  if (!checked_numel(s)) bad(fmt::format("{}: shape {} holds more than {} elements", ctx, shape_str(s), kMaxElements));
}

void check_memory(const Plan& p) {
  const MemoryPlan& m = p.memory;
  if (m.alignment == 0 || (m.alignment & (m.alignment - 1)) || m.alignment > kMaxArenaAlignment)
    bad(fmt::format("memory plan: arena alignment {} is not a power of two <= {}", m.alignment, kMaxArenaAlignment));
  if (m.arena_bytes > kMaxArenaBytes)
    bad(fmt::format("memory plan: arena_bytes {} exceeds the limit of {}", m.arena_bytes, kMaxArenaBytes));
  const int64_t nk = int64_t(p.kernels.size());
  for (size_t i = 0; i < m.buffers.size(); ++i) {
    const Buffer& b = m.buffers[i];
    if (b.offset % m.alignment) bad(fmt::format("buffer {}: offset {} is not {}-byte aligned", i, b.offset, m.alignment));
    if (b.offset > m.arena_bytes || b.size > m.arena_bytes - b.offset)
      bad(fmt::format("buffer {}: bytes [{}, +{}) lie outside the arena of {} bytes", i, b.offset, b.size, m.arena_bytes));
    if (b.first_kernel < -1 || b.first_kernel > nk || b.last_kernel < b.first_kernel || b.last_kernel > nk)
      bad(fmt::format("buffer {}: live range [{}, {}] is not within kernels [-1, {}]", i, b.first_kernel, b.last_kernel, nk));
  }
}

// Largest element position + 1 (padding lanes included), overflow-checked; nullopt on overflow.
std::optional<int64_t> checked_span(const Binding& b) {
  int64_t p = 0, t = 0;
  for (size_t i = 0; i < b.shape.size(); ++i) {
    int64_t last = b.shape[i] - 1;
    if (b.layout == Layout::NC4HW4 && i == 1) last /= 4;  // channel blocks
    if (!mul(last, b.strides[i], &t) || !add(p, t, &p)) return std::nullopt;
  }
  if (b.layout == Layout::NC4HW4 && !add(p, 3, &p)) return std::nullopt;  // the last block's 4 lanes
  if (!add(p, 1, &p)) return std::nullopt;
  return p;
}

void check_binding(const Plan& p, size_t i) {
  const Binding& b = p.bindings[i];
  const std::string ctx = ctx_binding(i, b);
  if (uint8_t(b.dtype) > uint8_t(DType::F16) || uint8_t(b.layout) > uint8_t(Layout::NC4HW4))
    bad(fmt::format("{}: unknown dtype #{} or layout #{}", ctx, unsigned(b.dtype), unsigned(b.layout)));
  check_shape(b.shape, 1, ctx);
  if (b.layout == Layout::NC4HW4 && b.shape.size() != 4) bad(fmt::format("{}: NC4HW4 layout with rank {}", ctx, b.shape.size()));
  if (b.strides.size() != b.shape.size()) bad(fmt::format("{}: {} strides for rank {}", ctx, b.strides.size(), b.shape.size()));
  for (size_t d = 0; d < b.strides.size(); ++d)
    if (b.strides[d] < 0 || b.strides[d] > kMaxElements || (b.strides[d] == 0 && b.shape[d] > 1))
      bad(fmt::format("{}: stride {} = {} (dims > 1 need a stride in [1, {}])", ctx, d, b.strides[d], kMaxElements));
  const uint64_t es = dtype_size(b.dtype);
  if (b.offset % es) bad(fmt::format("{}: offset {} is not aligned to its element size", ctx, b.offset));
  const auto span = checked_span(b);
  int64_t span_bytes = 0;
  if (!span || !mul(*span, int64_t(es), &span_bytes))
    bad(fmt::format("{}: shape {} with strides {} spans more bytes than int64 holds", ctx, shape_str(b.shape), shape_str(b.strides)));
  if (b.extent != uint64_t(span_bytes)) bad(fmt::format("{}: extent {} bytes, shape/strides span {} bytes", ctx, b.extent, span_bytes));
  // An injective layout holds at most one element per element-sized slot of its extent; this bounds
  // every vector a backend sizes from the shape by the arena.
  if (uint64_t(*checked_numel(b.shape)) * es > b.extent)
    bad(fmt::format("{}: {} elements do not fit its extent of {} bytes (overlapping strides)", ctx, *checked_numel(b.shape), b.extent));
  uint64_t end = 0;
  if (!addu(b.offset, b.extent, &end) || end > p.memory.arena_bytes)
    bad(fmt::format("{}: bytes [{}, +{}) lie outside the arena of {} bytes", ctx, b.offset, b.extent, p.memory.arena_bytes));
  if (b.buffer < 0 || size_t(b.buffer) >= p.memory.buffers.size())
    bad(fmt::format("{}: buffer {} does not exist ({} buffers)", ctx, b.buffer, p.memory.buffers.size()));
  const Buffer& buf = p.memory.buffers[size_t(b.buffer)];
  if (b.offset < buf.offset || end > buf.offset + buf.size)
    bad(fmt::format("{}: bytes [{}, {}) lie outside its buffer {} [{}, {})", ctx, b.offset, end, b.buffer, buf.offset, buf.offset + buf.size));
  if (b.view_of >= 0) {
    if (size_t(b.view_of) >= p.bindings.size() || size_t(b.view_of) == i)
      bad(fmt::format("{}: view_of {} is not another binding", ctx, b.view_of));
    const Binding& parent = p.bindings[size_t(b.view_of)];
    if (parent.buffer != b.buffer) bad(fmt::format("{}: is a view of binding {} in another buffer", ctx, b.view_of));
    if (parent.dtype != b.dtype) bad(fmt::format("{}: dtype {} differs from its parent's {}", ctx, to_string(b.dtype), to_string(parent.dtype)));
    if (b.offset < parent.offset || end > parent.offset + parent.extent)
      bad(fmt::format("{}: view bytes [{}, {}) lie outside its parent binding {}", ctx, b.offset, end, b.view_of));
  } else if (b.view_of != -1) {
    bad(fmt::format("{}: view_of {} (a binding index or -1)", ctx, b.view_of));
  }
}

// Views form a forest: no chain of view_of returns to where it started.
void check_views_acyclic(const Plan& p) {
  const size_t n = p.bindings.size();
  for (size_t i = 0; i < n; ++i) {
    size_t steps = 0;
    for (int32_t b = p.bindings[i].view_of; b >= 0; b = p.bindings[size_t(b)].view_of)
      if (++steps > n) bad(fmt::format("{}: view_of chain is a cycle", ctx_binding(i, p.bindings[i])));
  }
}

void check_weight(const Plan& p, size_t i) {
  const WeightRef& w = p.weight_refs[i];
  const std::string ctx = fmt::format("weight {} '{}'", i, w.name);
  if (uint8_t(w.dtype) > uint8_t(DType::F16)) bad(fmt::format("{}: unknown dtype #{}", ctx, unsigned(w.dtype)));
  check_shape(w.shape, 0, ctx);
  const uint64_t want = uint64_t(*checked_numel(w.shape)) * dtype_size(w.dtype);
  if (w.size != want) bad(fmt::format("{}: {} bytes, shape {} of {} needs {}", ctx, w.size, shape_str(w.shape), to_string(w.dtype), want));
  if (w.offset % kWeightAlignment) bad(fmt::format("{}: offset {} is not 16-byte aligned", ctx, w.offset));
  if (w.offset > p.weights.size() || w.size > p.weights.size() - w.offset)
    bad(fmt::format("{}: bytes [{}, +{}) lie outside the {}-byte weight blob", ctx, w.offset, w.size, p.weights.size()));
}

const Shape& operand_shape(const Plan& p, const Operand& o) {
  return o.type == Operand::Type::Weight ? p.weight_refs[o.index].shape : p.bindings[o.index].shape;
}

// Attribute names, kinds and value ranges against the op's AttrSpec (ir/src/op_table.cpp).
void check_attrs(const Kernel& kn, const ir::OpSchema& s, const std::string& ctx) {
  for (const auto& kv : kn.attrs) {
    const std::string& name = kv.first;  // (not a structured binding: clang < 16 cannot capture those)
    const ir::AttrValue& v = kv.second;
    const auto spec = std::find_if(s.attrs.begin(), s.attrs.end(), [&](const ir::AttrSpec& a) { return name == a.name; });
    if (spec == s.attrs.end()) bad(fmt::format("{}: attribute '{}' is not an attribute of {}", ctx, name, s.name));
    if (spec->kind != ir::kind_of(v))
      bad(fmt::format("{}: attribute '{}' has kind {}, expected {}", ctx, name, ir::to_string(ir::kind_of(v)), ir::to_string(spec->kind)));
    // Slice starts/ends are clamped to the dims (ONNX writes INT64_MAX for "to the end"); every other
    // integer attribute is an axis, a count or a size.
    const bool unbounded = s.type == ir::OpType::Slice && (name == "starts" || name == "ends");
    auto check_int = [&](int64_t x) {
      if (!unbounded && (x < -kMaxDim || x > kMaxDim))
        bad(fmt::format("{}: attribute '{}' value {} outside [-{}, {}]", ctx, name, x, kMaxDim, kMaxDim));
    };
    auto check_float = [&](float x) {
      if (!std::isfinite(x) || std::fabs(x) > float(kMaxDim))
        bad(fmt::format("{}: attribute '{}' value {} is not a finite number within +-{}", ctx, name, x, kMaxDim));
    };
    if (const auto* x = std::get_if<int64_t>(&v)) check_int(*x);
    if (const auto* x = std::get_if<float>(&v)) check_float(*x);
    if (const auto* x = std::get_if<std::vector<int64_t>>(&v)) {
      if (x->size() > kMaxAttrValues) bad(fmt::format("{}: attribute '{}' has {} values (limit {})", ctx, name, x->size(), kMaxAttrValues));
      for (int64_t e : *x) check_int(e);
    }
    if (const auto* x = std::get_if<std::vector<float>>(&v)) {
      if (x->size() > kMaxAttrValues) bad(fmt::format("{}: attribute '{}' has {} values (limit {})", ctx, name, x->size(), kMaxAttrValues));
      for (float e : *x) check_float(e);
    }
    if (const auto* x = std::get_if<std::string>(&v))
      if (x->size() > 256) bad(fmt::format("{}: attribute '{}' is a string of {} bytes", ctx, name, x->size()));
  }
  for (const auto& a : s.attrs)
    if (a.required && !kn.attrs.count(a.name)) bad(fmt::format("{}: required attribute '{}' is missing", ctx, a.name));
}

// The node the reference kernel and the CPU backend run for this kernel (attrs are what they read).
ir::Node node_of(const Kernel& kn, ir::OpType op) {
  ir::Node n;
  n.name = kn.name;
  n.op = op;
  n.attrs = kn.attrs;
  for (size_t j = 0; j < kn.operands.size(); ++j)
    n.inputs.push_back(kn.operands[j].type == Operand::Type::None ? std::string() : "in" + std::to_string(j));
  n.outputs = {"out"};
  return n;
}

// What the compiler derives from a conv kernel's attributes (compiler/passes/src/lower.cpp): the
// typed fields a device backend reads must say the same as the attributes the CPU backend reads.
void check_conv_agreement(const Plan& p, const Kernel& kn, const ir::Node& n, const std::string& ctx) {
  const Shape& x = p.bindings[kn.operands[0].index].shape;
  const Shape& w = operand_shape(p, kn.operands[1]);
  const bool one_d = w.size() == 3;
  const int64_t group = n.attr_int("group", 1);
  const ConvParams c = conv_params_from(n.attrs, w, ctx);
  const ConvParams& h = kn.conv;
  const std::pair<const char*, std::pair<int32_t, int32_t>> fields[] = {
      {"kernel_h", {h.kernel_h, c.kernel_h}},       {"kernel_w", {h.kernel_w, c.kernel_w}},
      {"stride_h", {h.stride_h, c.stride_h}},       {"stride_w", {h.stride_w, c.stride_w}},
      {"dilation_h", {h.dilation_h, c.dilation_h}}, {"dilation_w", {h.dilation_w, c.dilation_w}},
      {"pad_top", {h.pad_top, c.pad_top}},          {"pad_left", {h.pad_left, c.pad_left}},
      {"pad_bottom", {h.pad_bottom, c.pad_bottom}}, {"pad_right", {h.pad_right, c.pad_right}},
      {"groups", {h.groups, c.groups}},
  };
  if (!kn.has_conv) bad(fmt::format("{}: conv kind without conv parameters", ctx));
  for (const auto& [f, v] : fields)
    if (v.first != v.second)
      bad(fmt::format("{}: field conv.{} = {} disagrees with the attributes / weight shape ({})", ctx, f, v.first, v.second));
  // The kind: what lower.cpp's conv_kind() picks from the same shapes and attributes.
  KernelKind kind = KernelKind::Conv2d;
  if (one_d) kind = KernelKind::Conv1d;
  else if (group > 1 && group == x[1] && w[0] == x[1]) kind = KernelKind::ConvDepthwise;
  else {
    bool unit = w[2] == 1 && w[3] == 1 && group == 1;
    for (int64_t s : n.attr_ints("strides")) unit &= s == 1;
    for (int64_t q : n.attr_ints("pads")) unit &= q == 0;
    if (unit) kind = KernelKind::ConvPointwise;
  }
  if (kind != kn.kind) bad(fmt::format("{}: kind disagrees with its weight shape and attributes (they make it {})", ctx, kernel_kind_name(kind)));
  const Epilogue& e = kn.epilogue;
  const auto present = [&](size_t j) { return j < kn.operands.size() && kn.operands[j].type != Operand::Type::None; };
  const Activation act = ir::activation_attr(ir::OpType::FusedConv, n.attrs, "activation");
  if (size_t(e.activation) >= ir::all_activations().size() || e.activation != act)
    bad(fmt::format("{}: field epilogue.activation #{} disagrees with attribute 'activation' = '{}'", ctx, unsigned(e.activation), to_string(act)));
  const float alpha = ir::attr_float(ir::OpType::FusedConv, n.attrs, "alpha"), beta = ir::attr_float(ir::OpType::FusedConv, n.attrs, "beta");
  if (std::memcmp(&e.alpha, &alpha, 4) != 0 || std::memcmp(&e.beta, &beta, 4) != 0)
    bad(fmt::format("{}: fields epilogue.alpha/beta {}/{} disagree with the attributes {}/{}", ctx, e.alpha, e.beta, alpha, beta));
  if (e.has_bias != present(2) || e.has_residual != present(3) || e.has_blend != (present(4) && present(5)))
    bad(fmt::format("{}: fields epilogue.has_bias/has_residual/has_blend {}/{}/{} disagree with its operands", ctx, e.has_bias,
                    e.has_residual, e.has_blend));
}

void check_default_epilogue(const Kernel& kn, const std::string& ctx) {
  const Epilogue d;
  const Epilogue& e = kn.epilogue;
  if (kn.has_conv) bad(fmt::format("{}: conv parameters on a kernel that is not a conv", ctx));
  if (e.activation != d.activation || std::memcmp(&e.alpha, &d.alpha, 4) || std::memcmp(&e.beta, &d.beta, 4) ||
      e.has_bias || e.has_residual || e.has_blend)
    bad(fmt::format("{}: epilogue fields on a kernel that is not a conv", ctx));
}

// Spec constants, dispatch and workgroup: exactly what the compiler derives (lower.cpp).
void check_derived(const Plan& p, const Kernel& kn, const std::string& ctx) {
  const Binding& ob = p.bindings[kn.outputs[0]];
  std::vector<SpecConstant> sc = {{kSpecStorageF16, ob.dtype == DType::F16 ? 1 : 0}};
  if (is_conv_kind(kn.kind)) {
    const auto& c = kn.conv;
    const auto& e = kn.epilogue;
    sc.insert(sc.end(), {{kSpecActivation, int32_t(e.activation)}, {kSpecKernelH, c.kernel_h}, {kSpecKernelW, c.kernel_w},
                         {kSpecStrideH, c.stride_h}, {kSpecStrideW, c.stride_w}, {kSpecGroups, c.groups},
                         {kSpecHasBias, e.has_bias}, {kSpecHasResidual, e.has_residual}, {kSpecHasBlend, e.has_blend}});
  }
  bool same = sc.size() == kn.spec_constants.size();
  for (size_t i = 0; same && i < sc.size(); ++i) same = sc[i].id == kn.spec_constants[i].id && sc[i].value == kn.spec_constants[i].value;
  if (!same) bad(fmt::format("{}: spec_constants disagree with its conv parameters / output dtype", ctx));
  if (kn.storage != ob.dtype) bad(fmt::format("{}: storage {} differs from its output binding's dtype", ctx, unsigned(kn.storage)));
  if (uint8_t(kn.accumulate) > uint8_t(DType::F16)) bad(fmt::format("{}: unknown accumulate dtype #{}", ctx, unsigned(kn.accumulate)));
  const Shape& os = ob.shape;
  std::vector<uint32_t> dispatch, wg;
  const int64_t n = *checked_numel(os);
  const int64_t z = os.size() == 4 ? os[0] * (ob.layout == Layout::NC4HW4 ? (os[1] + 3) / 4 : os[1]) : 0;
  if (n > int64_t(UINT32_MAX) || z > int64_t(UINT32_MAX)) bad(fmt::format("{}: dispatch size exceeds 2^32", ctx));
  if (os.size() == 4) {
    dispatch = {uint32_t(os[3]), uint32_t(os[2]), uint32_t(z)};
    wg = {8, 8, 1};
  } else {
    dispatch = {uint32_t(n), 1, 1};
    wg = {64, 1, 1};
  }
  if (kn.dispatch != dispatch || kn.workgroup != wg)
    bad(fmt::format("{}: dispatch/workgroup fields disagree with its output shape {} (expected {}x{}x{} / {}x{}x{})", ctx,
                    shape_str(os), dispatch[0], dispatch[1], dispatch[2], wg[0], wg[1], wg[2]));
}

void check_kernel(const Plan& p, size_t k) {
  const Kernel& kn = p.kernels[k];
  const std::string ctx = ctx_kernel(k, kn);
  if (size_t(kn.kind) >= size_t(KernelKind::kCount)) bad(fmt::format("{}: unknown kernel kind #{}", ctx, unsigned(kn.kind)));
  const auto& info = kernel_kind_info(kn.kind);
  const ir::OpSchema* s = info.op ? &ir::op_schema(*info.op) : nullptr;
  const size_t min_in = s ? size_t(s->min_inputs) : 1, max_in = s ? size_t(s->max_inputs) : 1;
  if (kn.operands.size() < min_in || kn.operands.size() > max_in)
    bad(fmt::format("{}: {} operands, {} takes {}..{}", ctx, kn.operands.size(), s ? s->name : info.name, min_in, max_in));
  for (size_t j = 0; j < kn.operands.size(); ++j) {
    const Operand& o = kn.operands[j];
    if (uint8_t(o.type) > 2) bad(fmt::format("{}: operand {} has an unknown type #{}", ctx, j, unsigned(o.type)));
    if (o.type == Operand::Type::Binding && o.index >= p.bindings.size())
      bad(fmt::format("{}: operand {} names binding {} of {}", ctx, j, o.index, p.bindings.size()));
    if (o.type == Operand::Type::Weight && o.index >= p.weight_refs.size())
      bad(fmt::format("{}: operand {} names weight {} of {}", ctx, j, o.index, p.weight_refs.size()));
    if (o.type == Operand::Type::None && j < min_in) bad(fmt::format("{}: required operand {} is missing", ctx, j));
    if (o.type == Operand::Type::Binding && p.bindings[o.index].layout == Layout::NC4HW4 && !info.packed_ok)
      bad(fmt::format("{}: operand {} is NC4HW4, which {} does not take", ctx, j, info.name));
  }
  // Operand 0 is the activation every backend indexes as a binding.
  if (kn.operands[0].type != Operand::Type::Binding) bad(fmt::format("{}: operand 0 is not a binding", ctx));
  if (kn.outputs.size() != 1) bad(fmt::format("{}: {} outputs, expected 1", ctx, kn.outputs.size()));
  if (kn.bf16 && !p.bf16) bad(fmt::format("{}: field bf16 is set in a plan whose precision is {}, not bf16", ctx, precision_name(p)));
  if (kn.bf16 && !is_conv_kind(kn.kind)) bad(fmt::format("{}: field bf16 is set on a kernel that is not a conv", ctx));
  if (kn.bf16 && !kn.fp32_reason.empty())
    bad(fmt::format("{}: field bf16 is set on an FP32 island ({})", ctx, kn.fp32_reason));
  if (kn.outputs[0] >= p.bindings.size()) bad(fmt::format("{}: output binding {} of {}", ctx, kn.outputs[0], p.bindings.size()));
  const Binding& ob = p.bindings[kn.outputs[0]];
  if (ob.layout == Layout::NC4HW4 && !info.packed_ok) bad(fmt::format("{}: output is NC4HW4, which {} does not take", ctx, info.name));
  if (kn.dispatch.size() > 3 || kn.workgroup.size() > 3 || kn.spec_constants.size() > 64 || kn.fused_from.size() > 4096)
    bad(fmt::format("{}: oversized dispatch / workgroup / spec_constants / fused_from lists", ctx));
  if (!std::isfinite(kn.macs) || kn.macs < 0) bad(fmt::format("{}: macs {} is not a finite count", ctx, kn.macs));

  if (!s) {  // Copy / Reorder: the same values in a new shape (Copy) or layout / dtype (Reorder)
    if (!kn.attrs.empty()) bad(fmt::format("{}: has attributes, {} takes none", ctx, info.name));
    const Binding& ib = p.bindings[kn.operands[0].index];
    if (kn.kind == KernelKind::Reorder && ib.shape != ob.shape)
      bad(fmt::format("{}: reorders {} into {} (shapes must be equal)", ctx, shape_str(ib.shape), shape_str(ob.shape)));
    if (*checked_numel(ib.shape) != *checked_numel(ob.shape))
      bad(fmt::format("{}: copies {} into {} ({} vs {} elements)", ctx, shape_str(ib.shape), shape_str(ob.shape),
                      *checked_numel(ib.shape), *checked_numel(ob.shape)));
    check_default_epilogue(kn, ctx);
    check_derived(p, kn, ctx);
    return;
  }
  check_attrs(kn, *s, ctx);
  // Attribute semantics (counts, axes in range, group divides channels, perm a permutation, Resize
  // scales/sizes, Slice ranges, ...) are the op's shape inference on the operand shapes; its result
  // must be the output binding's shape.
  const ir::Node n = node_of(kn, s->type);
  std::vector<std::optional<Shape>> in;
  for (const auto& o : kn.operands) in.push_back(o.type == Operand::Type::None ? std::nullopt : std::optional<Shape>(operand_shape(p, o)));
  std::vector<Shape> out;
  try {
    if (s->type == ir::OpType::Resize && n.has_attr("scales")) {  // floor(dim * scale) must stay in range before the cast
      const Shape& x = *in[0];
      const auto sc = n.attr_floats("scales");
      for (size_t i = 0; i < sc.size() && i < x.size(); ++i)
        if (!(sc[i] > 0.f) || double(x[i]) * double(sc[i]) > double(kMaxDim))
          bad(fmt::format("attribute 'scales'[{}] = {} gives no output size in [1, {}]", i, sc[i], kMaxDim));
    }
    out = s->infer(n, in);
  } catch (const Error& e) {
    bad(fmt::format("{}: {}", ctx, e.message()));
  }
  if (out.size() != 1 || out[0] != ob.shape)
    bad(fmt::format("{}: output binding {} '{}' has shape {}, its operands and attributes give {}", ctx, kn.outputs[0], ob.name,
                    shape_str(ob.shape), out.empty() ? "nothing" : shape_str(out[0])));
  if (is_conv_kind(kn.kind)) {
    if (kn.operands[1].type != Operand::Type::Weight) bad(fmt::format("{}: operand 1 (conv weight) is not a weight", ctx));
    for (size_t j = 2; j < kn.operands.size() && j < 3; ++j)
      if (kn.operands[j].type == Operand::Type::Binding) bad(fmt::format("{}: operand 2 (bias) is not a weight", ctx));
    check_conv_agreement(p, kn, n, ctx);
  } else {
    check_default_epilogue(kn, ctx);
  }
  check_derived(p, kn, ctx);
}

void check_io(const Plan& p, const IoTensor& t, const char* what) {
  if (uint8_t(t.dtype) > uint8_t(DType::F16) || uint8_t(t.layout) > uint8_t(Layout::NC4HW4))
    bad(fmt::format("{} '{}': unknown dtype or layout", what, t.name));
  if (t.binding >= p.bindings.size()) bad(fmt::format("{} '{}': binding {} does not exist", what, t.name, t.binding));
  const Binding& b = p.bindings[t.binding];
  if (b.shape != t.shape) bad(fmt::format("{} '{}': shape {} differs from its binding's {}", what, t.name, shape_str(t.shape), shape_str(b.shape)));
  if (b.dtype != DType::F32 || b.layout != Layout::Plain || !b.is_dense())
    bad(fmt::format("{} '{}': binding must be dense plain f32", what, t.name));
  if (!t.mean.empty() && t.mean.size() != t.std.size()) bad(fmt::format("{} '{}': {} means but {} stds", what, t.name, t.mean.size(), t.std.size()));
  if (t.mean.size() > kMaxAttrValues) bad(fmt::format("{} '{}': {} means (limit {})", what, t.name, t.mean.size(), kMaxAttrValues));
}

// Kernel order against data: reads follow writes, graph inputs are read-only, buffers' live ranges
// cover every access, and buffers live at the same time do not share arena bytes.
void check_dataflow(const Plan& p) {
  const size_t nb = p.bindings.size();
  const int32_t nk = int32_t(p.kernels.size());
  // Bytes written so far, per buffer (a kernel may write one view of a root, e.g. one part of an
  // eliminated Concat); a read must find all of its bytes written.
  std::vector<std::vector<std::pair<uint64_t, uint64_t>>> written(p.memory.buffers.size());
  std::vector<bool> is_input(p.memory.buffers.size(), false);
  // A kernel's write covers its binding's span and, for plain planes with spare elements after each
  // (CompileOptions::pad_planes; channel stride above H*W), the last plane's spare elements too: the
  // slices of an eliminated Concat of such planes then cover its whole span. The spare elements are
  // never read. (c >= 2 bounds the stride by the span verified above.)
  auto mark = [&](uint32_t b) {
    const Binding& x = p.bindings[b];
    uint64_t hi = x.offset + x.extent;
    const auto& sh = x.shape;
    const auto& st = x.strides;
    if (x.layout == Layout::Plain && sh.size() == 4 && sh[1] >= 2 && sh[2] >= 1 && sh[3] >= 1 && st[3] == 1 && st[2] == sh[3] &&
        st[1] > sh[2] * sh[3])
      hi += uint64_t(st[1] - sh[2] * sh[3]) * dtype_size(x.dtype);
    written[size_t(x.buffer)].push_back({x.offset, hi});
  };
  auto covered = [&](uint32_t b) {
    const Binding& x = p.bindings[b];
    auto iv = written[size_t(x.buffer)];
    std::sort(iv.begin(), iv.end());
    uint64_t at = x.offset;
    for (const auto& [lo, hi] : iv)
      if (lo <= at && hi > at) at = hi;
    return at >= x.offset + x.extent;
  };
  // Buffers that hold bindings (several roots may share one: a view of a value that got no binding
  // of its own becomes a root in its parent's buffer).
  std::vector<bool> used(p.memory.buffers.size(), false);
  for (uint32_t b = 0; b < nb; ++b) used[size_t(p.bindings[b].buffer)] = true;
  for (const auto& t : p.inputs) {
    const int32_t buf = p.bindings[t.binding].buffer;
    is_input[size_t(buf)] = true;
    mark(t.binding);
    if (p.memory.buffers[size_t(buf)].first_kernel != -1)
      bad(fmt::format("input '{}': its buffer {} is not live before the first kernel", t.name, buf));
  }
  auto live_at = [&](uint32_t b, int32_t k, const std::string& ctx, const char* how) {
    const int32_t buf = p.bindings[b].buffer;
    const Buffer& B = p.memory.buffers[size_t(buf)];
    if (k < B.first_kernel || k > B.last_kernel)
      bad(fmt::format("{}: {} binding {} '{}' outside the live range [{}, {}] of its buffer {}", ctx, how, b, p.bindings[b].name,
                      B.first_kernel, B.last_kernel, buf));
  };
  for (int32_t k = 0; k < nk; ++k) {
    const Kernel& kn = p.kernels[size_t(k)];
    const std::string ctx = ctx_kernel(size_t(k), kn);
    for (size_t j = 0; j < kn.operands.size(); ++j) {
      const Operand& o = kn.operands[j];
      if (o.type != Operand::Type::Binding) continue;
      if (!covered(o.index))
        bad(fmt::format("{}: operand {} reads binding {} '{}' before any kernel writes (all of) it (and it is no graph input)", ctx, j, o.index,
                        p.bindings[o.index].name));
      live_at(o.index, k, ctx, "reads");
    }
    const uint32_t out = kn.outputs[0];
    if (is_input[size_t(p.bindings[out].buffer)]) bad(fmt::format("{}: writes binding {} '{}' into the buffer of a graph input", ctx, out, p.bindings[out].name));
    live_at(out, k, ctx, "writes");
    mark(out);
  }
  for (const auto& t : p.outputs) {
    const int32_t buf = p.bindings[t.binding].buffer;
    if (!covered(t.binding)) bad(fmt::format("output '{}': binding {} is never (fully) written", t.name, t.binding));
    if (p.memory.buffers[size_t(buf)].last_kernel != nk)
      bad(fmt::format("output '{}': its buffer {} is not live after the last kernel", t.name, buf));
  }
  // Buffers whose live ranges intersect must not overlap in the arena (sweep in offset order).
  std::vector<size_t> order;
  for (size_t i = 0; i < p.memory.buffers.size(); ++i)
    if (used[i] && p.memory.buffers[i].size > 0) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p.memory.buffers[a].offset < p.memory.buffers[b].offset; });
  for (size_t x = 0; x < order.size(); ++x) {
    const Buffer& A = p.memory.buffers[order[x]];
    for (size_t y = x + 1; y < order.size(); ++y) {
      const Buffer& B = p.memory.buffers[order[y]];
      if (B.offset >= A.offset + A.size) break;  // sorted by offset: no later buffer overlaps A
      if (A.first_kernel <= B.last_kernel && B.first_kernel <= A.last_kernel)
        bad(fmt::format("buffers {} [{}, {}) and {} [{}, {}) overlap in the arena while both are live (kernels [{}, {}] and [{}, {}])",
                        order[x], A.offset, A.offset + A.size, order[y], B.offset, B.offset + B.size, A.first_kernel, A.last_kernel,
                        B.first_kernel, B.last_kernel));
    }
  }
}

}  // namespace

void verify(const Plan& p) {
  if (p.format_version > kFormatVersion)
    bad(fmt::format("format version {} is newer than this build supports ({})", p.format_version, kFormatVersion));
  if (p.format_version < 1) bad(fmt::format("format version {} is not supported", p.format_version));
  if (uint8_t(p.backend) > uint8_t(Backend::Vulkan)) bad(fmt::format("unknown backend #{}", unsigned(p.backend)));
  if (p.bf16 && !p.fp16) bad("field bf16: precision bf16 needs fp16 storage (fp16 expected true, is false)");
  check_memory(p);
  for (size_t i = 0; i < p.bindings.size(); ++i) check_binding(p, i);
  check_views_acyclic(p);
  for (size_t i = 0; i < p.weight_refs.size(); ++i) check_weight(p, i);
  for (size_t k = 0; k < p.kernels.size(); ++k) check_kernel(p, k);
  for (const auto& t : p.inputs) check_io(p, t, "input");
  for (const auto& t : p.outputs) check_io(p, t, "output");
  if (p.outputs.empty()) bad("the plan has no outputs");
  check_dataflow(p);
}

}  // namespace vilrt::plan
