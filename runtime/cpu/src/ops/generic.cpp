// The reference fallback op (ref::run_node through the bindings) for kernels without a fast path.
#include "factories.h"

#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::cpu {
namespace {

// The reference fallback: reads operands through their bindings, runs ref::run_node, writes back.
// Allocates; used only for kernel shapes without a fast path (counted in describe()).
class GenericOp final : public Op {
 public:
  const Plan* p = nullptr;
  uint32_t k = 0;
  std::vector<Tensor> weights;  // by operand index (empty when a binding)
  std::string why;              // why the fast path refused the kernel
  void run(const RunEnv& e) const override {
    const Kernel& kn = p->kernels[k];
    std::vector<Tensor> owned(kn.operands.size());
    std::vector<const Tensor*> ins;
    for (size_t i = 0; i < kn.operands.size(); ++i) {
      const Operand& o = kn.operands[i];
      if (o.type == Operand::Type::None) { ins.push_back(nullptr); continue; }
      if (o.type == Operand::Type::Weight) { ins.push_back(&weights[i]); continue; }
      const Binding& b = p->bindings[o.index];
      owned[i] = plan_exec::read_binding(b, e.ptrs[o.index] - b.offset);
      ins.push_back(&owned[i]);
    }
    const Binding& ob = p->bindings[kn.outputs[0]];
    Tensor y;
    if (!plan::kernel_kind_info(kn.kind).op) {
      y = *ins.at(0);
      y.shape = ob.shape;
    } else {
      ir::Node n = node_of(kn);
      n.outputs = {ob.name};
      y = std::move(ref::run_node(n, ins).at(0));
    }
    plan_exec::write_binding(ob, y, e.ptrs[kn.outputs[0]] - ob.offset);
  }
  bool generic() const override { return true; }
  const char* impl() const override { return "reference"; }
  std::string fallback_reason() const override { return why; }
  uint64_t weight_bytes() const override {
    uint64_t s = 0;
    for (const auto& w : weights) s += uint64_t(w.size()) * 4;
    return s;
  }
};

}  // namespace

std::unique_ptr<Op> make_generic(const Plan& p, uint32_t k, std::string why) {
  auto op = std::make_unique<GenericOp>();
  op->why = std::move(why);
  op->p = &p;
  op->k = k;
  const Kernel& kn = p.kernels[k];
  op->weights.resize(kn.operands.size());
  for (size_t i = 0; i < kn.operands.size(); ++i)
    if (kn.operands[i].type == Operand::Type::Weight) op->weights[i] = p.weight(kn.operands[i].index);
  return op;
}

}  // namespace vilrt::cpu
