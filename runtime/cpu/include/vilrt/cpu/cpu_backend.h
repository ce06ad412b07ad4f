// vilrt/cpu/cpu_backend.h — the CPU backend: executes every plan kernel kind on the host.
//
// prepare() builds one Op per kernel through the kernel-kind dispatch table (ops.cpp): descriptors
// resolved from bindings, weights repacked for the GEMM micro-kernels (the plan's weights are not
// kept). Kernels whose operand layout has no fast path (e.g. NC4HW4 activations) run the reference
// kernel through the bindings (correct, allocating, slow) and are counted in describe().
// Each SegmentContext owns a fixed ThreadPool of BackendOptions::threads threads and per-thread
// scratch; execute() runs the kernels in plan order with no allocation on the fast paths.
// Thread-safety / failure: as rt::Backend (runtime/core backend.h).
#pragma once

#include <memory>

#include "vilrt/runtime/backend.h"

namespace vilrt::cpu {

std::unique_ptr<rt::Backend> make_backend();

}  // namespace vilrt::cpu
