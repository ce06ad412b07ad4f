// tests/conformance/case_table.h — the one table of kernel cases that every backend runs.
//
// A case is a small ir graph of one op or one fused block (attributes, seeded inputs and weights)
// that the real compiler lowers (every graph pass off but dead-code removal) to a plan, which each
// backend then runs: the reference plan executor, the CPU at every ISA level, Vulkan in every variant
// and layout (harness.h). The truth is ref::Executor on the source graph. A kernel that lands on a
// fallback (CPU: the reference kernel; Vulkan: the CPU backend) fails its case unless the case lists
// that fallback here with the reason the backend reports.
// Adding an op or a kernel form: add its cases to cases_*.cpp (docs/CONTRIBUTING.md).
// Thread-safety: cases() builds the table once (static local); a Case's build() is pure.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "tolerance.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/ir/graph.h"
#include "vilrt/runtime/backend.h"
#include "vilrt/tensor.h"

namespace vilrt::conformance {

enum class Target { Reference, Cpu, Vulkan };
const char* target_name(Target t);

// One backend run of a case.
struct Config {
  Target target = Target::Cpu;
  Regime regime = Regime::Fp32;
  rt::CpuIsa isa = rt::CpuIsa::Auto;                        // CPU
  compiler::LayoutPolicy layout = compiler::LayoutPolicy::Plain;
  bool texels = true;                                       // Vulkan: VulkanOptions::texel_buffers
  std::string str() const;                                  // "cpu fp16 avx2 plain"
};

// A graph, its activation inputs (seeded) and the name of its one output.
struct Built {
  ir::Graph g;
  std::map<std::string, Tensor> feeds;
};

// A fallback a case expects: on `target` (runs where `when` holds), a kernel reports `reason` (a
// substring of cpu::KernelImpl::fallback, or of the Vulkan backend's unsupported reason).
struct ExpectedFallback {
  Target target;
  std::function<bool(const Config&)> when;
  std::string reason;
};

struct Case {
  std::string name;  // unique, [A-Za-z0-9_]
  std::function<Built()> build;
  std::vector<ExpectedFallback> fallbacks = {};
  bool cpu = true, vulkan = true;  // backends that implement it (the op table marks the others)
  // The large sizes beyond the device limits (softmax / matmul over >= 119,808 positions, 1xN means
  // over >= 200,000 elements, element-wise ops over > 65,535 x local size): `slow` ones run in the
  // slow-labelled part (ctest -L slow); at least one per kind stays in the fast suite.
  bool large = false, slow = false;
  // CPU conv expectations: BF16 dot products under cpu.bf16 (GEMM convs with Cout/groups >= 32 and
  // Cin/groups*kh*kw >= 64); Winograd F(4x4, 3x3) otherwise (cpu::winograd_eligible).
  bool bf16 = false, winograd = false;
  // Vulkan: under NC4HW4 with texel buffers on, a texel family (conv4, dw4, pool4, scale4) must run.
  bool texel = false;
};

const std::vector<Case>& cases();
const Case& case_named(const std::string& name);  // throws std::out_of_range

// Builds cases: activation inputs x0, x1 ... and weights w0, w1 ... seeded in order; one node "k".
class Builder {
 public:
  Built b;
  uint64_t seed = 1;
  std::string in(Shape s, float lo = -1.f, float hi = 1.f);
  std::string w(Shape s, float lo = -1.f, float hi = 1.f);
  Built done(ir::OpType op, std::vector<std::string> ins, ir::Attrs a = {});
};

// The table, by family (cases_conv.cpp, cases_ops.cpp, cases_large.cpp).
void add_conv_cases(std::vector<Case>& v);
void add_op_cases(std::vector<Case>& v);
void add_large_cases(std::vector<Case>& v);

}  // namespace vilrt::conformance
