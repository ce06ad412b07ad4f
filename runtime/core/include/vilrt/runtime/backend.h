// vilrt/runtime/backend.h — the interface every execution backend (cpu, vulkan) implements.
//
// Life cycle: Engine picks a Backend from the explicit registry (registry.h), asks supports() for
// every plan kernel, and calls prepare() once per *segment* (a maximal run of consecutive kernels
// assigned to one backend) to get a PreparedSegment: the per-engine, immutable state (repacked
// weights, pipelines, tables). Each ExecutionContext asks every PreparedSegment for a
// SegmentContext (per-context scratch, device buffers, command buffers) and calls execute() on
// them in plan order on every run.
//
// Memory model: every ExecutionContext owns one host arena of plan.memory.arena_bytes (64-byte
// aligned). RunArgs::binding_ptrs[b] is the host address of binding b for this run: arena + offset,
// or, for zero-copied inputs/outputs and the views of them, the caller's memory. A CPU segment reads
// and writes there. A device segment uploads the bindings listed in SegmentIo::host_inputs before it
// runs and downloads SegmentIo::host_outputs after it (they cross a backend boundary or are plan
// I/O), so a kernel the GPU cannot run executes on the CPU with explicit transfers around it.
//
// Ownership: a PreparedSegment may keep references to the Plan (the Engine owns both and destroys
// segments first). A SegmentContext may keep references to its PreparedSegment.
// Thread-safety: Backend and PreparedSegment are used concurrently by many contexts (const
// methods must be thread-safe); a SegmentContext is used by one thread at a time.
// Failure: prepare() throws vilrt::Error (Unsupported naming the kernel, Device for device
// problems); execute() throws only for device loss (Device) or bugs (Internal) and must not
// allocate, do file I/O or log.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/profile.h"

namespace vilrt::rt {

// CPU instruction-set level. Auto = the best the machine supports; a forced level the machine
// lacks (or one of another architecture) is refused with Error(Device) at engine load.
// x86-64: Avx2 (AVX2+FMA+F16C), Avx512 (F/BW/VL/DQ). aarch64: Neon (ASIMD), NeonFp16 (ASIMD with
// FP16 arithmetic, armv8.2-a+fp16). Values are appended, never renumbered.
enum class CpuIsa : uint8_t { Auto, Scalar, Avx2, Avx512, Neon, NeonFp16 };
const char* to_string(CpuIsa isa) noexcept;
// "auto" | "scalar" | "avx2" | "avx512" | "neon" | "neon-fp16" -> the level; false for anything else.
bool parse_cpu_isa(std::string_view name, CpuIsa& out) noexcept;

// Options a backend gets at prepare().
struct BackendOptions {
  int threads = 0;          // worker threads for CPU work; 0 = one per hardware core
  CpuIsa cpu_isa = CpuIsa::Auto;
  bool cpu_bf16 = false;    // CPU: BF16 dot products for GEMM convs where the CPU has avx512_bf16
  bool cpu_fuse = true;     // CPU: fuse 1x1 conv -> depthwise conv pairs (intermediate kept in scratch)
  bool profile = false;     // contexts will pass a RunProfile
  int device_index = -1;    // device backends: -1 = first usable
};

struct Availability {
  bool available = false;
  std::string reason;   // why not, when unavailable ("no Vulkan 1.2 device", "built without ...")
  std::string device;   // what it runs on ("AMD EPYC, 2 threads, avx512", "NVIDIA ...")
};

// Which bindings a segment exchanges with the host arena (computed by the Engine).
struct SegmentIo {
  std::vector<uint32_t> host_inputs;   // read by this segment, produced outside it (plan input or another segment)
  std::vector<uint32_t> host_outputs;  // written by this segment, read outside it (plan output or a later segment)
};

struct RunArgs {
  std::span<uint8_t* const> binding_ptrs;  // host address of every plan binding for this run
  RunProfile* profile = nullptr;           // non-null when profiling: fill kernels[k] for k in segment
  uint8_t backend_id = 0;                  // value to store in KernelRecord::backend
};

class SegmentContext {
 public:
  virtual ~SegmentContext() = default;
  virtual void execute(const RunArgs& args) = 0;
};

class PreparedSegment {
 public:
  virtual ~PreparedSegment() = default;
  virtual std::unique_ptr<SegmentContext> create_context() const = 0;
  // Bytes of weights (as repacked) and of per-context scratch this segment holds.
  virtual uint64_t weight_bytes() const = 0;
  virtual uint64_t context_scratch_bytes() const = 0;
  // One line for the load-time log ("cpu: avx512, 2 threads, 183 kernels (4 generic)").
  virtual std::string describe() const = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;
  virtual Availability availability(const BackendOptions& opts) const = 0;
  // Whether this backend can run plan kernel k; when not, *why says what is missing.
  virtual bool supports(const plan::Plan& p, uint32_t k, std::string* why) const = 0;
  // Prepares kernels [first, last) of the plan. Called once per segment at engine load.
  virtual std::unique_ptr<PreparedSegment> prepare(const plan::Plan& p, uint32_t first, uint32_t last,
                                                   const SegmentIo& io, const BackendOptions& opts) const = 0;
};

}  // namespace vilrt::rt
