// The conv Op (dense / grouped GEMM, depthwise, BF16 dot-product) and its factory; shared with the
// pointwise->depthwise fusion (fusion.cpp), which reads its descriptors and weights.
// Failure: make_conv throws NoFast for bindings without a fast path. Thread-safety: run() is const.
#pragma once

#include "binding.h"

namespace vilrt::cpu {


class ConvOp final : public Op {
 public:
  ConvDesc d;
  PlaneRef x, y, res, ga, gb;
  bool depthwise = false;
  bool winograd = false;       // pk holds the Winograd-transformed weights (to_winograd)
  std::vector<float> a, bias;  // packed (GEMM) or plain (depthwise) weights
  std::vector<uint16_t> bf16w;  // BF16-pair packed weights when the BF16 kernel runs
  PackedConv pk;
  const KernelTable* t = nullptr;
  ConvFn bf16 = nullptr;
  int64_t scratch = 0;

  void run(const RunEnv& e) const override {
    ConvArgs args{x.at(e), y.at(e), res.at(e), ga.at(e), gb.at(e)};
    if (depthwise) t->conv_dw(d, a.data(), bias.data(), args, e.ex);
    else if (bf16) bf16(d, pk, args, e.ex);
    else if (winograd) t->conv_winograd(d, pk, args, e.ex);
    else t->conv_gemm(d, pk, args, e.ex);
  }
  int64_t scratch_floats(int) const override { return scratch; }
  uint64_t weight_bytes() const override { return (a.size() + bias.size()) * 4 + bf16w.size() * 2; }
  const char* impl() const override { return depthwise ? "conv_dw" : bf16 ? "conv_gemm_bf16" : winograd ? "conv_winograd" : "conv_gemm"; }
};

std::unique_ptr<Op> make_conv(const Plan& p, const Kernel& kn, const KernelTable& t);
// A GEMM conv's weights back as [cout][cin/groups * kh * kw], from the FP32 packing
// [g][cblock][K][mr] or the BF16 kernel's pairs over K [g][cblock][K/2][mr][2] (then the BF16 values;
// that packing is the non-row path's: call it on a BF16 conv only where conv_rowmode is false).
std::vector<float> gemm_weights(const ConvOp& op);
// Switches a GEMM conv with enough work per packed element to the BF16 dot-product kernel.
void to_bf16(ConvOp& op, const KernelTable& t);
// Switches a GEMM conv that winograd_eligible() takes to Winograd F(4x4, 3x3) (weights transformed
// here, at engine load). Returns whether it did.
bool to_winograd(ConvOp& op, const KernelTable& t);

}  // namespace vilrt::cpu
