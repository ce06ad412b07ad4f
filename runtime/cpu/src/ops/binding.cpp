// Binding helpers of the CPU ops (binding.h).
#include "binding.h"

namespace vilrt::cpu {


[[noreturn]] void no_fast(const std::string& why) { throw NoFast{why}; }

ir::Node node_of(const Kernel& kn) {
  ir::Node n;
  n.name = kn.name;
  n.attrs = kn.attrs;
  if (const auto& op = plan::kernel_kind_info(kn.kind).op) n.op = *op;
  return n;
}

const Binding& bind_of(const Plan& p, const Kernel& kn, size_t i) {
  if (i >= kn.operands.size() || kn.operands[i].type != Operand::Type::Binding) no_fast("operand " + std::to_string(i) + " is not a binding");
  return p.bindings[kn.operands[i].index];
}
bool has_operand(const Kernel& kn, size_t i) { return i < kn.operands.size() && kn.operands[i].type != Operand::Type::None; }
bool is_weight(const Kernel& kn, size_t i) { return i < kn.operands.size() && kn.operands[i].type == Operand::Type::Weight; }
std::vector<float> weight_of(const Plan& p, const Kernel& kn, size_t i) {
  if (!is_weight(kn, i)) no_fast("operand " + std::to_string(i) + " is not a weight");
  return p.weight(kn.operands[i].index).data;
}
Shape weight_shape(const Plan& p, const Kernel& kn, size_t i) {
  if (!is_weight(kn, i)) no_fast("operand " + std::to_string(i) + " is not a weight");
  return p.weight_refs[kn.operands[i].index].shape;
}

PlaneRef planes_of(const Plan& p, uint32_t bi) {
  const Binding& b = p.bindings[bi];
  if (b.layout != Layout::Plain) no_fast(std::string("binding '") + b.name + "' has layout " + plan::to_string(b.layout));
  PlaneRef r;
  r.b = bi;
  r.dt = b.dtype;
  r.valid = true;
  const auto& s = b.shape;
  const auto& t = b.strides;
  if (s.size() == 4) {
    if ((s[3] > 1 && t[3] != 1) || (s[2] > 1 && t[2] != s[3])) no_fast("binding '" + b.name + "' rows are not dense");
    r.n = s[0]; r.c = s[1]; r.h = s[2]; r.w = s[3]; r.sn = t[0]; r.sc = t[1];
  } else if (s.size() == 3) {
    if (s[2] > 1 && t[2] != 1) no_fast("binding '" + b.name + "' rows are not dense");
    r.n = s[0]; r.c = s[1]; r.w = s[2]; r.sn = t[0]; r.sc = t[1];
  } else if (s.size() == 2) {
    r.n = s[0]; r.c = s[1]; r.sn = t[0]; r.sc = t[1];
  } else {
    no_fast("binding '" + b.name + "' has rank " + std::to_string(s.size()));
  }
  return r;
}
PlaneRef operand_planes(const Plan& p, const Kernel& kn, size_t i) {
  if (!has_operand(kn, i)) return {};
  bind_of(p, kn, i);
  return planes_of(p, kn.operands[i].index);
}

StridedRef strided_of(const Plan& p, uint32_t bi, const Shape& out) {
  const Binding& b = p.bindings[bi];
  if (b.layout != Layout::Plain) no_fast(std::string("binding '") + b.name + "' has layout " + plan::to_string(b.layout));
  if (out.size() > size_t(kMaxRank) || b.shape.size() > out.size()) no_fast("rank above 6");
  StridedRef r;
  r.b = bi;
  r.dt = b.dtype;
  const size_t off = size_t(kMaxRank) - out.size(), boff = out.size() - b.shape.size();
  for (size_t i = 0; i < b.shape.size(); ++i) {
    const int64_t od = out[boff + i];
    if (b.shape[i] != od && b.shape[i] != 1) no_fast("shapes do not broadcast");
    r.st[off + boff + i] = (b.shape[i] == 1 && od != 1) ? 0 : b.strides[i];
  }
  return r;
}
void dims6(const Shape& out, int64_t* d) {
  const size_t off = size_t(kMaxRank) - out.size();
  for (int i = 0; i < kMaxRank; ++i) d[i] = 1;
  for (size_t i = 0; i < out.size(); ++i) d[off + i] = out[i];
}
// Merges adjacent dims where every operand is contiguous across them (longer inner rows).
void collapse(int64_t* d, std::vector<StridedRef*> ops) {
  auto drop = [&](int i) {  // removes dim i (its extent already folded elsewhere)
    for (int j = i; j > 0; --j) {
      d[j] = d[j - 1];
      for (auto* o : ops) o->st[j] = o->st[j - 1];
    }
    d[0] = 1;
    for (auto* o : ops) o->st[0] = 0;
  };
  for (int i = kMaxRank - 2; i >= 0;) {
    if (d[i] == 1) {
      bool any = false;
      for (int j = 0; j < i; ++j) any |= d[j] != 1;
      if (!any) break;
      drop(i);
      continue;
    }
    if (d[i + 1] == 1) {
      d[i + 1] = d[i];
      for (auto* o : ops) o->st[i + 1] = o->st[i];
      drop(i);
      continue;
    }
    bool ok = true;
    for (auto* o : ops) ok = ok && o->st[i] == o->st[i + 1] * d[i + 1];
    if (!ok) { --i; continue; }
    d[i + 1] *= d[i];
    drop(i);
  }
}

Act act_of(const ir::Node& n) {  // FusedConv's epilogue activation
  Act a;
  a.kind = ir::activation_attr(ir::OpType::FusedConv, n.attrs, "activation");
  a.alpha = ir::attr_float(ir::OpType::FusedConv, n.attrs, "alpha");
  a.beta = ir::attr_float(ir::OpType::FusedConv, n.attrs, "beta");
  return a;
}

}  // namespace vilrt::cpu
