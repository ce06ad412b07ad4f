// Plan kernels bound to CPU kernel functions: one Op per plan kernel, built at engine load
// (descriptors resolved, weights repacked), run with the context's binding pointers. Implemented in
// ops/: binding helpers, one file per op family, the kind -> factory dispatch table (ops/table.cpp).
// Thread-safety: an Op is immutable after construction; run() may be called from many contexts.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/cpu/kernels.h"

namespace vilrt::cpu {

struct RunEnv {
  std::span<uint8_t* const> ptrs;  // binding addresses
  Exec ex;
};

class Op {
 public:
  virtual ~Op() = default;
  virtual void run(const RunEnv& env) const = 0;
  virtual int64_t scratch_floats(int threads) const { (void)threads; return 0; }
  virtual uint64_t weight_bytes() const { return 0; }
  virtual bool generic() const { return false; }  // runs through the reference fallback
  // What runs: the kernel-table function the op calls ("conv_gemm", "conv_dw", "unary", ...),
  // "reference" for the reference fallback, "fused" for a slot whose work the next op does.
  virtual const char* impl() const = 0;
  // Why the reference fallback runs (the fast path's refusal); empty on a fast path.
  virtual std::string fallback_reason() const { return {}; }
};

// Builds the Op for plan kernel k. Never fails for a verified plan: kernels without a fast path get
// the generic reference op (allocating; counted in describe()).
// bf16: dense convs with enough work on the BF16 dot-product kernel; winograd: the convs
// winograd_eligible() takes on Winograd F(4x4, 3x3) (the FP32 path; BF16 keeps its GEMM).
std::unique_ptr<Op> make_op(const plan::Plan& p, uint32_t k, const KernelTable& t, int threads, bool bf16 = false,
                            bool winograd = false);

// Backend-level fusion over a segment's ops [first, first + ops.size()); the first op's slot of a
// fused pair becomes a no-op. (1) A 1x1 conv whose output only feeds the next kernel, a depthwise
// conv, becomes one banded op (the intermediate stays in scratch), where the intermediate is large
// (>= 4 MiB before a stride-2 depthwise, >= 6 MiB before stride 1). (2) A squeeze-excite whose output
// only feeds a direct 1x1 conv (one image, FP32 weights) becomes one op that scales the conv's
// weights by the SE scale instead of the tensor. Neither where the fused op's output may reuse its
// input's storage. Returns the number of each.
struct FuseCounts {
  int pw_dw = 0, se_pw = 0;
  int pw_dw_pw = 0;  // of pw_dw, those with their project 1x1 conv
  int conv_dw = 0, conv_dw_pw = 0;  // the same with a dense (row-mode) producer conv
  int dw_se_pw = 0;  // of se_pw, those whose depthwise producer pools in its epilogue
  int gqa_kv = 0;    // global-query attentions with their K / V 1x1 projections folded in
};
FuseCounts fuse_ops(const plan::Plan& p, uint32_t first, std::vector<std::unique_ptr<Op>>& ops, const KernelTable& t);

// When the CPU runs the whole plan, NC4HW4 activations can be reinterpreted as plain NCHW at the same
// offset (a plain tensor fits in its packed extent; channel-slice views at multiples of 4 keep their
// byte offset), so every kernel takes a fast path and Reorders become plain copies. Returns the
// relaid plan (with a copy of the weights, which the caller may free once the ops are built), or nullopt when some
// binding cannot be reinterpreted (e.g. a reshape view of a packed tensor). *count = bindings changed.
std::optional<plan::Plan> relayout_plain(const plan::Plan& p, int* count);

// Whether a fast path exists (for describe() / tests); why not in *why.
bool has_fast_path(const plan::Plan& p, uint32_t k, std::string* why);

}  // namespace vilrt::cpu
