// Lowering: optimised graph -> plan, as numbered phases run in order by lower() at the end of
// this file: kernel kinds, layout assignment with explicit reorders, reshape views, concat
// elimination, precision assignment (graph-level, on the lowered state of lowering.h); then
// lower_emit.cpp's kernel schedule, memory planning, bindings, kernels with weight packing, I/O
// (the plan itself).
#include <algorithm>
#include <cstring>
#include <numeric>
#include <set>
#include <sstream>

#include "graph_util.h"
#include "lowering.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/plan/half.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::OpType;
using plan::DType;
using plan::KernelKind;
using plan::Layout;

namespace {

using detail::align_up;
using detail::LIn;
using detail::LKernel;
using detail::Lowered;
using detail::Value;

std::optional<KernelKind> kind_for_op(OpType op) {
  for (size_t k = 0; k < size_t(KernelKind::kCount); ++k) {
    const auto& info = plan::kernel_kind_info(KernelKind(k));
    if (info.op && *info.op == op && !plan::is_conv_kind(KernelKind(k))) return KernelKind(k);
  }
  return std::nullopt;
}

KernelKind conv_kind(const ir::Graph& g, const ir::Node& n) {
  const Shape& w = g.shape_of(n.inputs[1]);
  if (w.size() == 3) return KernelKind::Conv1d;
  const Shape& x = g.shape_of(n.inputs[0]);
  const int64_t group = n.attr_int("group", 1);
  if (group > 1 && group == x[1] && w[0] == x[1]) return KernelKind::ConvDepthwise;
  bool unit = w[2] == 1 && w[3] == 1 && group == 1;
  for (int64_t s : n.attr_ints("strides")) unit &= s == 1;
  for (int64_t p : n.attr_ints("pads")) unit &= p == 0;
  return unit ? KernelKind::ConvPointwise : KernelKind::Conv2d;
}

// NC4HW4 and plain put every element of `s` at the same position: C % 4 == 0 and H == W == 1.
bool layouts_coincide(const Shape& s) { return s.size() == 4 && s[1] % 4 == 0 && s[2] == 1 && s[3] == 1; }

struct Lowering : Lowered {
  const ir::Graph& g;
  const PassContext& ctx;
  const CompileOptions& opts;
  CompileSummary* sum;

  void note(const std::string& s) { if (sum) sum->lowering_log.push_back(s); }

  int add_value(Value v) {
    values.push_back(std::move(v));
    return int(values.size()) - 1;
  }

  bool packed_policy() const {
    // Auto: NC4HW4 for Vulkan (vec4 shaders), plain NCHW for the CPU backend (its kernels are planar).
    return opts.layout == LayoutPolicy::Packed || (opts.layout == LayoutPolicy::Auto && opts.backend == plan::Backend::Vulkan);
  }

  // Phase 1, build: one kernel per inference node (kind from the op and, for convs, the shapes),
  // its inputs resolved to values or weights, one value per output; marks the graph outputs.
  void build() {
    for (const auto& in : g.inputs) {
      Value v{in.name, in.shape};
      v.graph_input = true;
      value_of[in.name] = add_value(v);
    }
    for (const auto& n : g.nodes) {
      if (n.training_only) continue;
      if (n.outputs.size() != 1) fail(ErrorCategory::Unsupported, "node '{}' ({}): {} outputs", n.name, ir::op_name(n.op), n.outputs.size());
      LKernel k;
      k.node = n;
      if (n.op == OpType::Conv) k.node.op = OpType::FusedConv;
      if (k.node.op == OpType::FusedConv) {
        k.kind = conv_kind(g, n);
      } else if (n.op == OpType::Reshape || n.op == OpType::Flatten || n.op == OpType::Identity || n.op == OpType::Dropout) {
        k.kind = KernelKind::Copy;
        k.is_reshape = true;
      } else if (auto kk = kind_for_op(n.op)) {
        k.kind = *kk;
      } else {
        fail(ErrorCategory::Unsupported, "node '{}': op {} has no plan kernel kind", n.name, ir::op_name(n.op));
      }
      for (const auto& in : n.inputs) {
        LIn li;
        if (in.empty()) li.t = LIn::T::None;
        else if (g.is_weight(in)) { li.t = LIn::T::Weight; li.weight = in; }
        else {
          auto it = value_of.find(in);
          if (it == value_of.end()) fail(ErrorCategory::Internal, "node '{}': input '{}' has no value", n.name, in);
          li.t = LIn::T::Value;
          li.value = it->second;
        }
        k.ins.push_back(li);
      }
      const auto& schema = ir::op_schema(n.op);
      if (schema.macs) {
        std::vector<std::optional<Shape>> is;
        for (const auto& in : n.inputs) is.emplace_back(in.empty() ? std::nullopt : std::optional<Shape>(g.shape_of(in)));
        k.macs = schema.macs(n, is, {g.shape_of(n.outputs[0])});
      }
      Value v{n.outputs[0], g.shape_of(n.outputs[0])};
      k.out = add_value(v);
      value_of[n.outputs[0]] = k.out;
      kernels.push_back(std::move(k));
    }
    for (const auto& o : g.outputs) {
      auto it = value_of.find(o);
      if (it == value_of.end()) fail(ErrorCategory::Unsupported, "graph output '{}' is not computed by a node", o);
      values[size_t(it->second)].graph_output = true;
    }
  }

  // Phase 2, assign_layouts: packed-capable kernels keep rank-4 activations in NC4HW4, everything
  // else plain; where a reader wants the other layout, a Reorder kernel (or a free view) converts.
  void assign_layouts() {
    for (auto& k : kernels) {
      k.packed = packed_policy() && plan::kernel_kind_info(k.kind).packed_ok && !k.is_reshape;
      Value& v = values[size_t(k.out)];
      v.layout = k.packed && v.shape.size() == 4 ? Layout::NC4HW4 : Layout::Plain;
    }
    for (auto& v : values) v.strides = plan::dense_strides(v.layout, v.shape);
    if (opts.pad_planes && opts.backend == plan::Backend::Cpu && !packed_policy()) pad_planes();
    std::map<std::pair<int, int>, int> converted;  // (value, layout) -> value
    std::vector<LKernel> out;
    auto convert = [&](int v, Layout want, std::vector<LKernel>& sink) {
      auto key = std::make_pair(v, int(want));
      if (auto it = converted.find(key); it != converted.end()) return it->second;
      Value nv = values[size_t(v)];
      nv.layout = want;
      nv.strides = plan::dense_strides(want, nv.shape);
      nv.graph_input = nv.graph_output = false;
      nv.name = values[size_t(v)].name + (want == Layout::NC4HW4 ? ".nc4hw4" : ".plain");
      int id;
      if (layouts_coincide(nv.shape)) {  // same bytes either way: a view
        nv.alias = v;
        nv.alias_offset = 0;
        id = add_value(nv);
        if (sum) ++sum->views;
      } else {
        id = add_value(nv);
        LKernel r;
        r.kind = KernelKind::Reorder;
        r.node.name = "reorder." + values[size_t(v)].name;
        r.node.op = OpType::Identity;
        r.ins = {LIn{LIn::T::Value, v, {}}};
        r.out = id;
        r.packed = true;
        sink.push_back(std::move(r));
        note(fmt::format("reorder '{}' {} -> {}", values[size_t(v)].name, plan::to_string(values[size_t(v)].layout), plan::to_string(want)));
        if (sum) ++sum->reorders;
      }
      converted[key] = id;
      return id;
    };
    for (auto& k : kernels) {
      for (auto& in : k.ins) {
        if (in.t != LIn::T::Value) continue;
        const Value& v = values[size_t(in.value)];
        if (v.shape.size() != 4) continue;
        const Layout want = k.packed ? Layout::NC4HW4 : Layout::Plain;
        if (v.layout != want) in.value = convert(in.value, want, out);
      }
      out.push_back(std::move(k));
    }
    kernels = std::move(out);
    // graph outputs are plain: convert and let the converted value carry the output name
    for (size_t i = 0; i < values.size(); ++i) {
      if (!values[i].graph_output || values[i].layout == Layout::Plain) continue;
      const std::string name = values[i].name;
      values[i].graph_output = false;
      values[i].name = name + ".nc4hw4";
      std::vector<LKernel> tail;
      const int id = convert(int(i), Layout::Plain, tail);
      values[size_t(id)].name = name;
      values[size_t(id)].graph_output = true;
      for (auto& t : tail) kernels.push_back(std::move(t));
    }
  }

  // Part of phase 2 (CompileOptions::pad_planes): channel planes whose dense stride is a multiple of
  // 4 KiB get kPlanePadElements spare elements each, except the inputs and outputs of reshapes.
  void pad_planes() {
    std::vector<bool> reshaped(values.size(), false);  // Reshape/Flatten ends stay dense: their views stay free
    for (const auto& k : kernels) {
      if (!k.is_reshape) continue;
      reshaped[size_t(k.out)] = true;
      for (const auto& in : k.ins)
        if (in.t == LIn::T::Value) reshaped[size_t(in.value)] = true;
    }
    for (size_t i = 0; i < values.size(); ++i) {
      Value& v = values[i];
      if (reshaped[i]) continue;
      if (v.layout != Layout::Plain || v.shape.size() != 4 || v.graph_input || v.graph_output || v.alias >= 0 || v.shape[1] < 2) continue;
      const int64_t hw = v.shape[2] * v.shape[3];
      if (hw == 0 || hw % 1024 != 0) continue;
      const int64_t plane = hw + kPlanePadElements;
      v.strides = {v.shape[1] * plane, plane, v.shape[3], 1};
      if (sum) ++sum->padded_planes;
    }
  }

  // Phase 3, make_views: a Reshape / Flatten of a dense plain tensor becomes a view (kernel
  // removed); otherwise it stays a Copy kernel.
  void make_views() {
    for (auto& k : kernels) {
      if (!k.is_reshape || k.removed) continue;
      const int in = k.ins[0].value;
      const Value& iv = values[size_t(in)];
      Value& ov = values[size_t(k.out)];
      if (iv.layout == Layout::Plain && iv.strides == plan::dense_strides(Layout::Plain, iv.shape) && ov.layout == Layout::Plain &&
          !(iv.graph_input && ov.graph_output)) {
        ov.alias = in;
        ov.alias_offset = 0;
        k.removed = true;
        if (sum) ++sum->views;
      }
    }
  }

  std::vector<std::vector<int>> aliases_of() const {
    std::vector<std::vector<int>> r(values.size());
    for (size_t i = 0; i < values.size(); ++i)
      if (values[i].alias >= 0) r[size_t(values[i].alias)].push_back(int(i));
    return r;
  }

  // Phase 4, eliminate_concats: a Concat whose producers can write straight into their slice of
  // its output is removed (the inputs become strided views of it).
  void eliminate_concats() {
    if (!opts.concat_elimination) return;
    std::vector<int> producer(values.size(), -1);
    for (size_t k = 0; k < kernels.size(); ++k)
      if (!kernels[k].removed) producer[size_t(kernels[k].out)] = int(k);
    for (auto& k : kernels) {
      if (k.kind != KernelKind::Concat || k.removed) continue;
      const auto al = aliases_of();
      const Value& ov = values[size_t(k.out)];
      int64_t axis = k.node.attr_int("axis", 0);
      if (axis < 0) axis += int64_t(ov.shape.size());
      bool ok = ov.alias < 0;
      std::set<int> seen;
      int64_t off = 0;
      std::vector<int64_t> offsets;
      for (size_t i = 0; i < k.ins.size() && ok; ++i) {
        const int x = k.ins[i].value;
        const Value& xv = values[size_t(x)];
        const int p = producer[size_t(x)];
        ok &= k.ins[i].t == LIn::T::Value && p >= 0 && !xv.graph_input && !xv.graph_output && xv.alias < 0 &&
              al[size_t(x)].empty() && seen.insert(x).second && xv.layout == ov.layout;
        if (ok && kernels[size_t(p)].kind == KernelKind::Concat) ok = false;
        if (ok && ov.layout == Layout::NC4HW4 && axis == 1)
          ok = off % 4 == 0 && (i + 1 == k.ins.size() || xv.shape[1] % 4 == 0);
        offsets.push_back(off);
        if (ok) off += xv.shape[size_t(axis)];
      }
      if (!ok) {
        note(fmt::format("concat '{}' kept (an input cannot be written in place)", k.node.name));
        continue;
      }
      for (size_t i = 0; i < k.ins.size(); ++i) {
        Value& xv = values[size_t(k.ins[i].value)];
        xv.alias = k.out;
        xv.strides = ov.strides;
        const int64_t o = offsets[i];
        if (ov.layout == Layout::NC4HW4)
          xv.alias_offset = axis == 1 ? (o / 4) * ov.strides[1] : o * ov.strides[size_t(axis)];
        else
          xv.alias_offset = o * ov.strides[size_t(axis)];
      }
      k.removed = true;
      note(fmt::format("concat '{}' eliminated: {} producers write into its slices", k.node.name, k.ins.size()));
      if (sum) ++sum->concats_eliminated;
    }
  }

  bool override_fp32(const LKernel& k) const {
    if (opts.fp32_nodes.empty()) return false;
    auto names = ctx.origins_of(k.node.name);
    names.push_back(k.node.name);
    for (const auto& want : opts.fp32_nodes)
      if (std::find(names.begin(), names.end(), want) != names.end()) return true;
    return false;
  }

  // Phase 5, assign_precision: with fp16, FP32 islands and --fp32-node kernels stay FP32; a root
  // buffer is FP16 unless a writer is FP32, a reader needs FP32, or it is graph I/O.
  // Under bf16: the convs that produce a graph output directly or through kernels with one activation
  // input and no weights of their own (a resize, an activation, a copy): the logits convs.
  std::vector<bool> logits_convs() const {
    std::vector<bool> mark(kernels.size(), false);
    std::vector<int> writer(values.size(), -1);
    for (size_t i = 0; i < kernels.size(); ++i)
      if (!kernels[i].removed) writer[size_t(kernels[i].out)] = int(i);
    for (size_t v = 0; v < values.size(); ++v) {
      if (!values[v].graph_output) continue;
      for (int w = writer[v], hops = 0; w >= 0 && hops < 8; ++hops) {
        const LKernel& k = kernels[size_t(w)];
        if (plan::is_conv_kind(k.kind)) {
          mark[size_t(w)] = true;
          break;
        }
        int in = -1, n = 0;
        for (const auto& x : k.ins)
          if (x.t == LIn::T::Value) { in = x.value; ++n; } else if (x.t == LIn::T::Weight) n = 2;
        if (n != 1) break;
        w = writer[size_t(in)];
      }
    }
    return mark;
  }

  void assign_precision() {
    const std::vector<bool> logits = opts.bf16 ? logits_convs() : std::vector<bool>(kernels.size(), false);
    for (size_t ki = 0; ki < kernels.size(); ++ki) {
      auto& k = kernels[ki];
      if (k.removed) continue;
      const auto& info = plan::kernel_kind_info(k.kind);
      if (!opts.fp16) continue;
      if (override_fp32(k)) {
        k.fp32 = k.fp32_inputs = true;
        k.fp32_reason = "--fp32-node";
      } else if (logits[ki]) {
        k.fp32 = true;  // the logits conv: its BF16 rounding would move the road decision
        k.fp32_reason = "logits conv";
      } else if (info.fp32_island) {
        k.fp32 = true;
        k.fp32_inputs = info.fp32_inputs;
        k.fp32_reason = k.kind == KernelKind::Softmax ? "softmax logits" :
                        k.kind == KernelKind::LayerNorm ? "normalisation statistics" :
                        k.kind == KernelKind::GlobalQueryAttention ? "attention sums" : "long reduction";
      }
    }
    if (opts.bf16)
      for (auto& k : kernels)
        if (!k.removed && !k.fp32 && plan::is_conv_kind(k.kind) && k.kind != KernelKind::ConvDepthwise) {
          const Shape& w = g.shape_of(k.node.inputs[1]);
          const int64_t cout_g = w[0] / std::max<int64_t>(1, k.node.attr_int("group", 1));
          // The default rule (plan::kBf16MinCoutPerGroup), or every dense conv as a candidate of
          // the calibration (vilrt/api/calibrate.h).
          k.bf16 = opts.bf16_all_convs || cout_g >= plan::kBf16MinCoutPerGroup;
        }
    // A root buffer is FP16 unless a writer is FP32, a reader needs FP32, or it is graph I/O.
    std::vector<bool> f32(values.size(), !opts.fp16);
    for (size_t i = 0; i < values.size(); ++i)
      if (values[i].graph_input || values[i].graph_output) f32[size_t(root(int(i)))] = true;
    for (const auto& k : kernels) {
      if (k.removed) continue;
      if (k.fp32) f32[size_t(root(k.out))] = true;
      if (k.fp32_inputs)
        for (const auto& in : k.ins)
          if (in.t == LIn::T::Value) f32[size_t(root(in.value))] = true;
    }
    for (size_t i = 0; i < values.size(); ++i) values[i].dtype = f32[size_t(root(int(i)))] ? DType::F32 : DType::F16;
    if (sum)
      for (const auto& k : kernels)
        if (!k.removed && k.fp32) ++sum->fp32_kernels;
  }
};

// Phase 0, check_options: options lower() cannot honour are InvalidArgument.
void check_options(const CompileOptions& opts) {
  if (opts.arena_alignment == 0 || (opts.arena_alignment & (opts.arena_alignment - 1)))
    fail(ErrorCategory::InvalidArgument, "arena alignment {} is not a power of two", opts.arena_alignment);
}

}  // namespace

plan::Plan lower(const ir::Graph& g, const PassContext& ctx, const CompileOptions& opts, CompileSummary* sum) {
  check_options(opts);
  Lowering L{{}, g, ctx, opts, sum};
  L.build();
  L.assign_layouts();
  L.make_views();
  L.eliminate_concats();
  L.assign_precision();
  return detail::emit_plan(g, ctx, opts, sum, L);
}

}  // namespace vilrt::compiler
