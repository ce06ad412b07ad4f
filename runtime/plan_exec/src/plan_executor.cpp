#include "vilrt/plan_exec/plan_executor.h"

#include <cstring>

#include "vilrt/plan/half.h"
#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::plan_exec {

using plan::Binding;
using plan::DType;
using plan::Layout;

namespace {

template <typename F>
void for_each_index(const Shape& s, F f) {
  const int64_t n = numel(s);
  std::vector<int64_t> idx(s.size(), 0);
  for (int64_t flat = 0; flat < n; ++flat) {
    f(flat, idx);
    for (int64_t d = int64_t(s.size()) - 1; d >= 0; --d) {
      if (++idx[size_t(d)] < s[size_t(d)]) break;
      idx[size_t(d)] = 0;
    }
  }
}

float load(const uint8_t* p, DType dt) {
  if (dt == DType::F32) { float f; std::memcpy(&f, p, 4); return f; }
  uint16_t h;
  std::memcpy(&h, p, 2);
  return plan::half_to_float(h);
}

void store(uint8_t* p, DType dt, float v) {
  if (dt == DType::F32) { std::memcpy(p, &v, 4); return; }
  const uint16_t h = plan::float_to_half(v);
  std::memcpy(p, &h, 2);
}

}  // namespace

Tensor read_binding(const Binding& b, const uint8_t* arena) {
  Tensor t(b.shape);
  const size_t es = plan::dtype_size(b.dtype);
  const uint8_t* base = arena + b.offset;
  for_each_index(b.shape, [&](int64_t flat, const std::vector<int64_t>& idx) {
    t.data[size_t(flat)] = load(base + size_t(b.position(idx)) * es, b.dtype);
  });
  return t;
}

void write_binding(const Binding& b, const Tensor& t, uint8_t* arena) {
  if (t.shape != b.shape)
    fail(ErrorCategory::Internal, "binding '{}': writing shape {} into shape {}", b.name, shape_str(t.shape), shape_str(b.shape));
  const size_t es = plan::dtype_size(b.dtype);
  uint8_t* base = arena + b.offset;
  for_each_index(b.shape, [&](int64_t flat, const std::vector<int64_t>& idx) {
    store(base + size_t(b.position(idx)) * es, b.dtype, t.data[size_t(flat)]);
  });
  if (b.layout == Layout::NC4HW4 && b.shape[1] % 4) {  // zero the padding lanes of the last block
    const int64_t c0 = b.shape[1];
    for (int64_t n = 0; n < b.shape[0]; ++n)
      for (int64_t c = c0; c < (c0 + 3) / 4 * 4; ++c)
        for (int64_t h = 0; h < b.shape[2]; ++h)
          for (int64_t w = 0; w < b.shape[3]; ++w) store(base + size_t(b.position({n, c, h, w})) * es, b.dtype, 0.f);
  }
}

PlanExecutor::PlanExecutor(const plan::Plan& p) : p_(p) {
  weights_.reserve(p.weight_refs.size());
  for (uint32_t i = 0; i < p.weight_refs.size(); ++i) weights_.push_back(p.weight(i));
}

std::map<std::string, Tensor> PlanExecutor::run(const std::map<std::string, Tensor>& inputs) const {
  for (const auto& [name, t] : inputs) {
    bool known = false;
    for (const auto& in : p_.inputs) known |= in.name == name;
    if (!known) fail(ErrorCategory::InvalidArgument, "'{}' is not an input of the plan", name);
  }
  std::vector<uint8_t> arena(p_.memory.arena_bytes, 0);
  for (const auto& in : p_.inputs) {
    auto it = inputs.find(in.name);
    if (it == inputs.end()) fail(ErrorCategory::InvalidArgument, "input '{}' ({}) was not given", in.name, shape_str(in.shape));
    if (it->second.shape != in.shape || it->second.data.size() != size_t(numel(in.shape)))
      fail(ErrorCategory::InvalidArgument, "input '{}' has shape {}, the plan expects {}", in.name, shape_str(it->second.shape),
           shape_str(in.shape));
    write_binding(p_.bindings[in.binding], it->second, arena.data());
  }
  for (size_t k = 0; k < p_.kernels.size(); ++k) {
    const plan::Kernel& kn = p_.kernels[k];
    const auto& info = plan::kernel_kind_info(kn.kind);
    try {
      std::vector<Tensor> owned;
      owned.reserve(kn.operands.size());
      std::vector<const Tensor*> ins;
      for (const auto& o : kn.operands) {
        if (o.type == plan::Operand::Type::None) { ins.push_back(nullptr); continue; }
        if (o.type == plan::Operand::Type::Weight) { ins.push_back(&weights_[o.index]); continue; }
        owned.push_back(read_binding(p_.bindings[o.index], arena.data()));
        ins.push_back(&owned.back());
      }
      const Binding& out = p_.bindings[kn.outputs.at(0)];
      Tensor y;
      if (!info.op) {  // Copy / Reorder: same values, new shape / layout / dtype
        y = *ins.at(0);
        if (numel(y.shape) != numel(out.shape))
          fail(ErrorCategory::InvalidModel, "copies {} into {}", shape_str(y.shape), shape_str(out.shape));
        y.shape = out.shape;
      } else {
        ir::Node n;
        n.name = kn.name;
        n.op = *info.op;
        n.attrs = kn.attrs;
        n.outputs = {out.name};
        auto ys = ref::run_node(n, ins);
        y = std::move(ys.at(0));
      }
      write_binding(out, y, arena.data());
    } catch (const Error& e) {
      fail(e.category(), "kernel {} '{}' ({}): {}", k, kn.name, info.name, e.message());
    }
  }
  std::map<std::string, Tensor> result;
  for (const auto& o : p_.outputs) result[o.name] = read_binding(p_.bindings[o.binding], arena.data());
  return result;
}

std::map<std::string, Tensor> run_plan(const plan::Plan& p, const std::map<std::string, Tensor>& inputs) {
  return PlanExecutor(p).run(inputs);
}

}  // namespace vilrt::plan_exec
