// Lowering, phases 6-11: from the lowered values and kernels (lowering.h) to the plan: the kernel
// schedule, memory planning (one arena buffer per root value, placed by plan_memory), bindings,
// plan kernels with their weights packed once each, the I/O tensors, the compile summary.
#include <algorithm>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "lowering.h"
#include "memory_plan.h"
#include "vilrt/error.h"
#include "vilrt/plan/half.h"

namespace vilrt::compiler::detail {

using plan::DType;
using plan::KernelKind;
using plan::Layout;

int64_t Lowered::elements_of(const Value& v) {
  if (v.layout != Layout::Plain) return plan::dense_elements(v.layout, v.shape);
  int64_t last = 0;
  for (size_t i = 0; i < v.shape.size(); ++i) {
    if (v.shape[i] == 0) return 0;
    last += (v.shape[i] - 1) * v.strides[i];
  }
  return std::max(last + 1, v.shape.empty() ? 1 : v.shape[0] * v.strides[0]);  // padded planes: the last one's spare elements too
}

namespace {

std::vector<float> parse_floats(const std::string& s) {
  std::vector<float> r;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try { r.push_back(std::stof(item)); } catch (...) { return {}; }
  }
  return r;
}

struct Emitter {
  const ir::Graph& g;
  const PassContext& ctx;
  const CompileOptions& opts;
  CompileSummary* sum;
  Lowered& st;
  std::vector<Value>& values = st.values;
  const std::map<std::string, int>& value_of = st.value_of;
  std::vector<LKernel>& kernels = st.kernels;

  int root(int v) const { return st.root(v); }
  static int64_t elements_of(const Value& v) { return Lowered::elements_of(v); }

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

}  // namespace

plan::Plan emit_plan(const ir::Graph& g, const PassContext& ctx, const CompileOptions& opts, CompileSummary* sum, Lowered& st) {
  Emitter e{g, ctx, opts, sum, st};
  const std::vector<LKernel> ks = e.schedule();
  const Emitter::Arena arena = e.plan_arena(ks);
  plan::Plan p;
  const std::vector<int> binding_of = e.emit_memory(arena, p);
  e.emit_kernels(ks, binding_of, p);
  e.emit_io(binding_of, p);
  e.summarize(p);
  return p;
}

}  // namespace vilrt::compiler::detail
