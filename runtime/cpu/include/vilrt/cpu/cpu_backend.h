// vilrt/cpu/cpu_backend.h — the CPU backend: executes every plan kernel kind on the host.
//
// prepare() builds one Op per kernel through the kernel-kind dispatch table (src/ops/table.cpp): descriptors
// resolved from bindings, weights repacked for the GEMM micro-kernels (the plan's weights are not
// kept). Kernels whose operand layout has no fast path (e.g. NC4HW4 activations) run the reference
// kernel through the bindings (correct, allocating, slow) and are counted in describe().
// Each SegmentContext owns a fixed ThreadPool of BackendOptions::threads threads and per-thread
// scratch; execute() runs the kernels in plan order with no allocation on the fast paths.
// Thread-safety / failure: as rt::Backend (runtime/core backend.h).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vilrt/runtime/backend.h"

namespace vilrt::cpu {

std::unique_ptr<rt::Backend> make_backend();

// What a prepared CPU segment runs for one plan kernel.
struct KernelImpl {
  uint32_t kernel = 0;   // plan kernel index
  std::string impl;      // kernel-table function ("conv_gemm", "conv_gemm_bf16", "conv_dw", "unary", ...),
                         // "reference" (the reference fallback) or "fused" (the next kernel's op does its work)
  std::string fallback;  // why the fast path refused the kernel; empty unless impl == "reference"
};
// The implementation of every kernel of a segment that make_backend()->prepare() returned (tests and
// tools assert what ran). Throws Error(InvalidArgument) when seg is not a CPU segment.
std::vector<KernelImpl> kernel_impls(const rt::PreparedSegment& seg);

}  // namespace vilrt::cpu
