// Plan bindings and kernel operands as the CPU ops see them: descriptors resolved at engine load
// (PlaneRef / StridedRef), turned into kernel arguments per run (at()). Private to runtime/cpu/src/ops.
// Failure: the helpers throw NoFast (caught by make_op, which then builds the reference op) when a
// binding has no fast-path form; they never throw vilrt::Error for a verified plan.
// Thread-safety: plain values and pure functions.
#pragma once

#include <cstring>
#include <string>
#include <vector>

#include "../ops.h"
#include "vilrt/ir/graph.h"

namespace vilrt::cpu {


using plan::Binding;
using plan::Kernel;
using plan::KernelKind;
using plan::Layout;
using plan::Operand;
using plan::Plan;

struct NoFast {
  std::string why;
};
[[noreturn]] void no_fast(const std::string& why);  // throws NoFast{why}

// The kernel as an ir::Node (name, attrs, op) for attribute lookups and the reference fallback.
ir::Node node_of(const Kernel& kn);
// Operand i as a binding / weight; NoFast when it is something else.
const Binding& bind_of(const Plan& p, const Kernel& kn, size_t i);
bool has_operand(const Kernel& kn, size_t i);
bool is_weight(const Kernel& kn, size_t i);
std::vector<float> weight_of(const Plan& p, const Kernel& kn, size_t i);
Shape weight_shape(const Plan& p, const Kernel& kn, size_t i);

// A binding as planes (rank 2..4 with dense rows).
struct PlaneRef {
  uint32_t b = 0;
  DType dt = DType::F32;
  int64_t sn = 0, sc = 0, n = 1, c = 1, h = 1, w = 1;
  bool valid = false;
  Planes at(const RunEnv& e) const { return valid ? Planes{e.ptrs[b], dt, sn, sc} : Planes{}; }
};
PlaneRef planes_of(const Plan& p, uint32_t bi);
PlaneRef operand_planes(const Plan& p, const Kernel& kn, size_t i);  // invalid (empty) when the operand is absent

// A binding broadcast into a rank-6 index space of `out` dims.
struct StridedRef {
  uint32_t b = 0;
  DType dt = DType::F32;
  int64_t elem_off = 0;
  int64_t st[kMaxRank] = {0, 0, 0, 0, 0, 0};
  Strided at(const RunEnv& e) const {
    Strided s;
    s.p = e.ptrs[b] + elem_off * int64_t(plan::dtype_size(dt));
    s.dt = dt;
    std::memcpy(s.st, st, sizeof(st));
    return s;
  }
};
StridedRef strided_of(const Plan& p, uint32_t bi, const Shape& out);
void dims6(const Shape& out, int64_t* d);  // out's dims right-aligned in 6, leading 1s

// Merges adjacent dims where every operand is contiguous across them (longer inner rows).
void collapse(int64_t* d, std::vector<StridedRef*> ops);

// The conv epilogue activation from a kernel's attributes ("activation", "alpha", "beta").
Act act_of(const ir::Node& n);

}  // namespace vilrt::cpu
