// Lowering: optimised graph -> plan, as numbered phases run in order by lower() at the end of
// this file: kernel kinds, layout assignment with explicit reorders, reshape views, concat
// elimination, precision assignment (graph-level, on the Lowering state), then the kernel
// schedule, memory planning, bindings, kernels with weight packing, I/O (the plan itself).
#include <algorithm>
#include <cstring>
#include <numeric>
#include <set>
#include <sstream>

#include "graph_util.h"
#include "memory_plan.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/plan/half.h"
#include "vilrt/error.h"

namespace vilrt::compiler {

using ir::OpType;
using plan::DType;
using plan::KernelKind;
using plan::Layout;

namespace {

struct Value {
  std::string name;
  Shape shape;
  Layout layout = Layout::Plain;
  DType dtype = DType::F32;
  bool graph_input = false, graph_output = false;
  int alias = -1;               // value whose storage this one views
  int64_t alias_offset = 0;     // element offset into the parent's storage
  std::vector<int64_t> strides; // physical element strides
  bool used = false;
};

struct LIn {
  enum class T { None, Value, Weight } t = T::None;
  int value = -1;
  std::string weight;
};

struct LKernel {
  KernelKind kind = KernelKind::Copy;
  ir::Node node;  // op + attrs (+ name)
  std::vector<LIn> ins;
  int out = -1;
  bool packed = false;
  bool removed = false;
  bool fp32 = false, fp32_inputs = false;
  std::string fp32_reason;
  bool bf16 = false;  // bf16 plans: BF16 dot products allowed (plan::Kernel::bf16)
  double macs = 0;
  bool is_reshape = false;
};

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

std::vector<float> parse_floats(const std::string& s) {
  std::vector<float> r;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try { r.push_back(std::stof(item)); } catch (...) { return {}; }
  }
  return r;
}

// NC4HW4 and plain put every element of `s` at the same position: C % 4 == 0 and H == W == 1.
bool layouts_coincide(const Shape& s) { return s.size() == 4 && s[1] % 4 == 0 && s[2] == 1 && s[3] == 1; }

uint64_t align_up(uint64_t x, uint64_t a) { return (x + a - 1) / a * a; }

struct Lowering {
  const ir::Graph& g;
  const PassContext& ctx;
  const CompileOptions& opts;
  CompileSummary* sum;
  std::vector<Value> values;
  std::map<std::string, int> value_of;
  std::vector<LKernel> kernels;

  void note(const std::string& s) { if (sum) sum->lowering_log.push_back(s); }

  int add_value(Value v) {
    values.push_back(std::move(v));
    return int(values.size()) - 1;
  }

  int root(int v) const {
    while (values[size_t(v)].alias >= 0) v = values[size_t(v)].alias;
    return v;
  }

  // Elements a value's storage spans: dense, or the padded planes of pad_planes.
  static int64_t elements_of(const Value& v) {
    if (v.layout != Layout::Plain) return plan::dense_elements(v.layout, v.shape);
    int64_t last = 0;
    for (size_t i = 0; i < v.shape.size(); ++i) {
      if (v.shape[i] == 0) return 0;
      last += (v.shape[i] - 1) * v.strides[i];
    }
    return std::max(last + 1, v.shape.empty() ? 1 : v.shape[0] * v.strides[0]);  // padded planes: the last one's spare elements too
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

  // ---- after the graph-level phases: the plan itself ----

  // Phase 6, schedule: drops removed kernels (what is left is the plan's kernel order) and marks
  // as used every value a kept kernel reads or writes, and the graph inputs and outputs.
  std::vector<LKernel> schedule() {
    std::vector<LKernel> ks;
    for (auto& k : kernels)
      if (!k.removed) ks.push_back(std::move(k));
    for (const auto& k : ks) {
      values[size_t(k.out)].used = true;
      for (const auto& in : k.ins)
        if (in.t == LIn::T::Value) values[size_t(in.value)].used = true;
    }
    for (auto& v : values)
      if (v.graph_input || v.graph_output) v.used = true;
    return ks;
  }

  struct Arena {
    std::vector<int> roots;                    // value index of each buffer, in value order
    std::vector<detail::Interval> intervals;   // per buffer: aligned size, first and last kernel
    detail::MemoryAssignment mem;              // per buffer offset, arena size
  };

  // Phase 7, plan_arena: one buffer per used root value, live from its first writer (graph input:
  // before the first kernel) to its last reader (graph output: after the last), placed by plan_memory.
  Arena plan_arena(const std::vector<LKernel>& ks) const {
    const int K = int(ks.size());
    std::vector<int> first(values.size(), std::numeric_limits<int>::max()), last(values.size(), -1);
    for (size_t i = 0; i < values.size(); ++i) {
      if (!values[i].used) continue;
      const int r = root(int(i));
      if (values[i].graph_input) first[size_t(r)] = -1;
      if (values[i].graph_output) last[size_t(r)] = K;
    }
    for (int k = 0; k < K; ++k) {
      const int r = root(ks[size_t(k)].out);
      first[size_t(r)] = std::min(first[size_t(r)], k);
      last[size_t(r)] = std::max(last[size_t(r)], k);
      for (const auto& in : ks[size_t(k)].ins)
        if (in.t == LIn::T::Value) {
          const int rr = root(in.value);
          last[size_t(rr)] = std::max(last[size_t(rr)], k);
          first[size_t(rr)] = std::min(first[size_t(rr)], k);
        }
    }
    Arena a;
    for (size_t i = 0; i < values.size(); ++i) {
      if (!values[i].used || values[i].alias >= 0) continue;
      const Value& v = values[i];
      const uint64_t bytes = uint64_t(elements_of(v)) * plan::dtype_size(v.dtype);
      a.roots.push_back(int(i));
      a.intervals.push_back({align_up(std::max<uint64_t>(bytes, 1), opts.arena_alignment), first[i], std::max(first[i], last[i])});
    }
    a.mem = detail::plan_memory(a.intervals, opts.arena_alignment, opts.memory_reuse);
    return a;
  }

  // Phase 8, emit_memory: the plan header, its buffers and one binding per used value (in value
  // order); a binding's offset adds up its alias chain, view_of names the binding it views.
  // Returns the binding index of each value (-1: unused).
  std::vector<int> emit_memory(const Arena& a, plan::Plan& p) const {
    p.compiler_version = compiler_version();
    p.model_name = g.name;
    p.backend = opts.backend;
    p.fp16 = opts.fp16;
    p.bf16 = opts.fp16 && opts.bf16;
    p.features.fp16_storage = opts.fp16;
    p.features.fp16_arithmetic = false;
    p.features.subgroup_size = 0;
    p.memory.alignment = opts.arena_alignment;
    p.memory.arena_bytes = a.mem.arena_bytes;
    p.memory.no_reuse_bytes = a.mem.no_reuse_bytes;
    std::vector<int> buffer_of(values.size(), -1);
    for (size_t r = 0; r < a.roots.size(); ++r) {
      buffer_of[size_t(a.roots[r])] = int(r);
      p.memory.buffers.push_back({a.mem.offsets[r], a.intervals[r].size, a.intervals[r].first, a.intervals[r].last});
    }
    std::vector<int> binding_of(values.size(), -1);
    for (size_t i = 0; i < values.size(); ++i) {
      if (!values[i].used) continue;
      binding_of[i] = int(p.bindings.size());
      p.bindings.emplace_back();
    }
    for (size_t i = 0; i < values.size(); ++i) {
      if (binding_of[i] < 0) continue;
      const Value& v = values[i];
      plan::Binding& b = p.bindings[size_t(binding_of[i])];
      b.name = v.name;
      b.dtype = v.dtype;
      b.layout = v.layout;
      b.shape = v.shape;
      b.strides = v.strides;
      int64_t elem = 0;
      for (int c = int(i); values[size_t(c)].alias >= 0; c = values[size_t(c)].alias) elem += values[size_t(c)].alias_offset;
      b.buffer = buffer_of[size_t(root(int(i)))];
      b.offset = p.memory.buffers[size_t(b.buffer)].offset + uint64_t(elem) * plan::dtype_size(v.dtype);
      b.extent = b.span_bytes();
      b.view_of = v.alias >= 0 ? binding_of[size_t(v.alias)] : -1;
    }
    return binding_of;
  }

  // Phase 9, emit_kernels: one plan kernel per scheduled kernel (operands, attributes, storage,
  // conv parameters and epilogue, spec constants, dispatch); weights are packed as first used.
  void emit_kernels(const std::vector<LKernel>& ks, const std::vector<int>& binding_of, plan::Plan& p) const {
    WeightPacker weights(g, opts, p);
    weights.reserve(ks);
    for (const auto& k : ks) {
      plan::Kernel pk;
      pk.kind = k.kind;
      pk.name = k.node.name.empty() ? values[size_t(k.out)].name : k.node.name;
      pk.fused_from = k.kind == KernelKind::Reorder ? std::vector<std::string>{} : ctx.origins_of(k.node.name);
      const bool fp16_kernel = opts.fp16 && !k.fp32;
      for (const auto& in : k.ins) {
        plan::Operand o;
        if (in.t == LIn::T::Value) {
          o.type = plan::Operand::Type::Binding;
          o.index = uint32_t(binding_of[size_t(in.value)]);
        } else if (in.t == LIn::T::Weight) {
          const Shape& ws = g.weights.at(in.weight).shape;
          o.type = plan::Operand::Type::Weight;
          o.index = weights.ref(in.weight, fp16_kernel && ws.size() >= 2 ? DType::F16 : DType::F32);
        }
        pk.operands.push_back(o);
      }
      pk.outputs = {uint32_t(binding_of[size_t(k.out)])};
      if (k.kind != KernelKind::Reorder && k.kind != KernelKind::Copy) pk.attrs = k.node.attrs;
      const plan::Binding& ob = p.bindings[pk.outputs[0]];
      pk.storage = ob.dtype;
      pk.fp32_reason = k.fp32_reason;
      pk.bf16 = k.bf16;
      pk.macs = k.macs;
      pk.spec_constants.push_back({plan::kSpecStorageF16, ob.dtype == DType::F16 ? 1 : 0});
      if (plan::is_conv_kind(k.kind)) set_conv(k.node, pk);
      set_dispatch(ob, pk);
      p.kernels.push_back(std::move(pk));
    }
  }

  // Phase 10, emit_io: the plan's inputs (with the graph's mean/std/layout metadata) and outputs
  // (bound to the value carrying the output name), and the graph metadata.
  void emit_io(const std::vector<int>& binding_of, plan::Plan& p) const {
    auto meta = [&](const std::string& k) {
      auto it = g.metadata.find(k);
      return it == g.metadata.end() ? std::string() : it->second;
    };
    for (const auto& in : g.inputs) {
      plan::IoTensor t;
      t.name = in.name;
      t.binding = uint32_t(binding_of[size_t(value_of.at(in.name))]);
      t.shape = in.shape;
      t.mean = parse_floats(meta("input." + in.name + ".mean"));
      t.std = parse_floats(meta("input." + in.name + ".std"));
      if (t.mean.size() != t.std.size()) t.mean.clear(), t.std.clear();
      t.description = meta("input." + in.name + ".layout");
      p.inputs.push_back(std::move(t));
    }
    for (const auto& o : g.outputs) {
      plan::IoTensor t;
      t.name = o;
      int id = -1;
      for (size_t i = 0; i < values.size(); ++i)
        if (values[i].graph_output && values[i].name == o) id = int(i);
      if (id < 0) fail(ErrorCategory::Internal, "graph output '{}' lost in lowering", o);
      t.binding = uint32_t(binding_of[size_t(id)]);
      t.shape = values[size_t(id)].shape;
      t.description = meta("output." + o);
      p.outputs.push_back(std::move(t));
    }
    p.metadata = g.metadata;
  }

  // Phase 11, summarize: kernel counts by kind, weight and arena bytes into the compile summary.
  void summarize(const plan::Plan& p) const {
    if (!sum) return;
    sum->kernels = p.kernels.size();
    for (const auto& k : p.kernels) ++sum->kernels_by_kind[plan::kernel_kind_name(k.kind)];
    sum->weight_bytes = p.weights.size();
    sum->arena_bytes = p.memory.arena_bytes;
    sum->no_reuse_bytes = p.memory.no_reuse_bytes;
  }

 private:
  // The plan's weight blob: each (weight, dtype) packed once, at kWeightAlignment, in first-use order.
  struct WeightPacker {
    const ir::Graph& g;
    const CompileOptions& opts;
    plan::Plan& p;
    std::map<std::pair<std::string, int>, uint32_t> ids;

    WeightPacker(const ir::Graph& graph, const CompileOptions& o, plan::Plan& plan) : g(graph), opts(o), p(plan) {}

    // Sizes the blob once (no regrowth copies of ~50 MB).
    void reserve(const std::vector<LKernel>& ks) {
      uint64_t total = 0;
      std::set<std::pair<std::string, int>> seen;
      for (const auto& k : ks)
        for (const auto& in : k.ins)
          if (in.t == LIn::T::Weight) {
            const Tensor& t = g.weights.at(in.weight);
            const bool f16 = opts.fp16 && !k.fp32 && t.shape.size() >= 2;
            if (seen.emplace(in.weight, int(f16)).second)
              total = align_up(total, plan::kWeightAlignment) + t.data.size() * (f16 ? 2 : 4);
          }
      p.weights.reserve(total);
    }

    // The weight_refs index of `name` stored as `dt`, appending it on first use.
    uint32_t ref(const std::string& name, DType dt) {
      auto key = std::make_pair(name, int(dt));
      if (auto it = ids.find(key); it != ids.end()) return it->second;
      const Tensor& t = g.weights.at(name);
      plan::WeightRef r{name, dt, t.shape, align_up(p.weights.size(), plan::kWeightAlignment), t.data.size() * plan::dtype_size(dt)};
      p.weights.resize(r.offset + r.size, 0);
      uint8_t* dst = p.weights.data() + r.offset;
      if (dt == DType::F32) {
        std::memcpy(dst, t.data.data(), r.size);
      } else {
        for (size_t e = 0; e < t.data.size(); ++e) {
          const uint16_t h = plan::float_to_half(t.data[e]);
          std::memcpy(dst + 2 * e, &h, 2);
        }
      }
      const uint32_t id = uint32_t(p.weight_refs.size());
      p.weight_refs.push_back(std::move(r));
      ids[key] = id;
      return id;
    }
  };

  // Conv geometry, epilogue and their spec constants from a (Fused)Conv node.
  void set_conv(const ir::Node& n, plan::Kernel& pk) const {
    const Shape& w = g.shape_of(n.inputs[1]);
    pk.has_conv = true;
    pk.conv = plan::conv_params_from(n.attrs, w, fmt::format("node '{}' ({})", n.name, ir::op_name(n.op)));
    const plan::ConvParams& c = pk.conv;
    auto& e = pk.epilogue;
    e.activation = ir::activation_attr(ir::OpType::FusedConv, n.attrs, "activation");
    e.alpha = ir::attr_float(ir::OpType::FusedConv, n.attrs, "alpha");
    e.beta = ir::attr_float(ir::OpType::FusedConv, n.attrs, "beta");
    e.has_bias = n.has_input(2);
    e.has_residual = n.has_input(3);
    e.has_blend = n.has_input(4) && n.has_input(5);
    pk.spec_constants.push_back({plan::kSpecActivation, int32_t(e.activation)});
    pk.spec_constants.push_back({plan::kSpecKernelH, c.kernel_h});
    pk.spec_constants.push_back({plan::kSpecKernelW, c.kernel_w});
    pk.spec_constants.push_back({plan::kSpecStrideH, c.stride_h});
    pk.spec_constants.push_back({plan::kSpecStrideW, c.stride_w});
    pk.spec_constants.push_back({plan::kSpecGroups, c.groups});
    pk.spec_constants.push_back({plan::kSpecHasBias, e.has_bias});
    pk.spec_constants.push_back({plan::kSpecHasResidual, e.has_residual});
    pk.spec_constants.push_back({plan::kSpecHasBlend, e.has_blend});
  }

  // Rank-4 outputs: one invocation per (W, H, N x channel slices) in 8x8 groups; else one per element.
  static void set_dispatch(const plan::Binding& ob, plan::Kernel& pk) {
    const Shape& os = ob.shape;
    if (os.size() == 4) {
      const int64_t cz = ob.layout == Layout::NC4HW4 ? (os[1] + 3) / 4 : os[1];
      pk.dispatch = {uint32_t(os[3]), uint32_t(os[2]), uint32_t(os[0] * cz)};
      pk.workgroup = {8, 8, 1};
    } else {
      pk.dispatch = {uint32_t(numel(os)), 1, 1};
      pk.workgroup = {64, 1, 1};
    }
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
  Lowering L{g, ctx, opts, sum, {}, {}, {}};
  L.build();
  L.assign_layouts();
  L.make_views();
  L.eliminate_concats();
  L.assign_precision();
  const std::vector<LKernel> ks = L.schedule();
  const Lowering::Arena arena = L.plan_arena(ks);
  plan::Plan p;
  const std::vector<int> binding_of = L.emit_memory(arena, p);
  L.emit_kernels(ks, binding_of, p);
  L.emit_io(binding_of, p);
  L.summarize(p);
  return p;
}

}  // namespace vilrt::compiler
