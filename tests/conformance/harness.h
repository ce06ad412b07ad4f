// tests/conformance/harness.h — runs a case of the table (case_table.h) through the compiler and a
// backend, and checks it against the truth (ref::Executor on the source graph) with the tolerance of
// its precision regime (tolerance.h). The CPU and reference runners live here; the Vulkan runner is
// in test_vulkan.cpp (only the Vulkan tests link the device layer, so the CPU part builds lean).
// Failures are gtest failures naming the case, the configuration and the kernel (index, name, kind).
#pragma once

#include <string>
#include <vector>

#include "case_table.h"
#include "vilrt/plan/plan.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::conformance {

// The compile options of a configuration: every graph pass off but dead-code removal (so the graph
// reaches the lowering as written), no concat elimination, the target's backend, layout and precision.
compiler::CompileOptions compile_options(const Config& c);
// The case compiled for a configuration. Fp16Arith also asks every kernel with FP16 storage for FP16
// arithmetic (Kernel::accumulate), which the compiler does not do yet.
plan::Plan compile_case(const Built& b, const Config& c);
// ref::Executor on the source graph: the one output.
Tensor truth(const Built& b);

// Runs an engine over inputs; returns the one output.
std::vector<float> run_engine(const rt::Engine& e, const Built& b);

// Checks out against want under c.regime's tolerance (EXPECT failures naming `what`).
void expect_close(const std::vector<float>& out, const Tensor& want, Regime r, const std::string& what);

// The reference plan executor on the plan of each (precision, layout).
void check_reference(const Case& cs);
// The CPU backend at c.isa: numerics and what ran (cpu::kernel_impls).
void check_cpu(const Case& cs, const Config& c);

// CPU worker threads of the engines (the aarch64 lean build's qemu run sets 1: see tests/deploy).
int cpu_threads();

}  // namespace vilrt::conformance
