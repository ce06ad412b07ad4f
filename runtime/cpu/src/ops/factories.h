// The Op factories of the kernel families, one per family file; the dispatch table (table.cpp)
// maps plan kernel kinds to them. Each builds the Op for a kernel of its kinds at engine load and
// throws NoFast (binding.h) when the kernel's bindings or attributes have no fast path.
#pragma once

#include "binding.h"

namespace vilrt::cpu {

std::unique_ptr<Op> make_conv(const Plan& p, const Kernel& kn, const KernelTable& t);            // conv.cpp
std::unique_ptr<Op> make_elementwise(const Plan& p, const Kernel& kn, const KernelTable& t);     // eltwise.cpp
std::unique_ptr<Op> make_copy(const Plan& p, const Kernel& kn, const KernelTable& t);            // eltwise.cpp
std::unique_ptr<Op> make_concat(const Plan& p, const Kernel& kn, const KernelTable& t);          // eltwise.cpp
std::unique_ptr<Op> make_batchnorm(const Plan& p, const Kernel& kn, const KernelTable& t);       // reduce.cpp
std::unique_ptr<Op> make_pool(const Plan& p, const Kernel& kn, const KernelTable& t);            // reduce.cpp
std::unique_ptr<Op> make_reduce_mean(const Plan& p, const Kernel& kn, const KernelTable& t);     // reduce.cpp
std::unique_ptr<Op> make_rows(const Plan& p, const Kernel& kn, const KernelTable& t);            // reduce.cpp
std::unique_ptr<Op> make_matmul(const Plan& p, const Kernel& kn, const KernelTable& t);          // dense.cpp
std::unique_ptr<Op> make_gemm(const Plan& p, const Kernel& kn, const KernelTable& t);            // dense.cpp
std::unique_ptr<Op> make_resize(const Plan& p, const Kernel& kn, const KernelTable& t);          // resize.cpp
std::unique_ptr<Op> make_fused_attention(const Plan& p, const Kernel& kn, const KernelTable& t); // attention.cpp
// A squeeze-excite op's operands and weights (pointers into the op, which must outlive the view),
// for the backend fusion of SE into the 1x1 conv it feeds (fusion.cpp); false for any other op.
struct SeView {
  const PlaneRef* x = nullptr;
  int64_t s = 0;
  const float *w1 = nullptr, *b1 = nullptr, *w2 = nullptr, *b2 = nullptr;
  const Act* act = nullptr;
  const Act* gate = nullptr;
};
bool se_view(const Op& op, SeView& v);                                                           // attention.cpp
// What the K/V projection folding reads of a global-query attention op (pointers into it).
struct GqaView {
  const StridedRef *q = nullptr, *y = nullptr;
  const PlaneRef *k = nullptr, *v = nullptr;
  int64_t b = 1, d = 0, n = 0;
  float scale = 1.f;
};
bool gqa_view(const Op& op, GqaView& v);                                                         // attention.cpp
// The reference op for kernel k (generic.cpp), `why` the fast path's refusal; never throws for a
// verified plan.
std::unique_ptr<Op> make_generic(const Plan& p, uint32_t k, std::string why);

}  // namespace vilrt::cpu
