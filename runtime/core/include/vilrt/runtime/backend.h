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
#include <filesystem>
#include <functional>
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

// CPU backend configuration (EngineOptions::cpu).
struct CpuOptions {
  CpuIsa isa = CpuIsa::Auto;  // force an ISA level (tests, --isa); Auto = best available
  // Reduced-precision compute: dense/pointwise convs with enough work use AVX-512 BF16 dot products
  // (inputs and weights rounded to bfloat16, FP32 accumulation) where the CPU has avx512_bf16;
  // ignored elsewhere. The plan format cannot request this yet, so it is an option.
  bool bf16 = false;
  // Run a 1x1 conv whose output only feeds the next kernel, a depthwise conv, as one banded kernel
  // (the intermediate never reaches the arena; its profile record reads 0 and the depthwise's holds both).
  bool fuse = true;
  // Dense stride-1 3x3 convs with enough channels run as Winograd F(4x4, 3x3) (cpu::winograd_eligible;
  // FP32 arithmetic, within 1e-4 relative of the direct conv); false: all on the GEMM conv.
  bool winograd = true;
};

// Vulkan backend configuration (EngineOptions::vulkan). Declared here so callers need no Vulkan
// header. Engines whose device fields (index .. tune_host_allocator) are equal share one device.
struct VulkanOptions {
  int device_index = -1;             // >= 0: that physical device (enumeration order, `--device N`)
  std::string device_name;           // non-empty (and index < 0): first device whose name contains it
  bool validation = false;           // enable VK_LAYER_KHRONOS_validation (if installed); messages are counted
  bool require_validation = false;   // ... and fail if it is not installed
  bool allow_cpu_device = true;      // accept a CPU implementation (lavapipe / SwiftShader)
  std::string loader_library;        // "" = libvulkan.so.1
  uint32_t descriptor_sets = 4096;   // capacity of the device's descriptor pool
  uint64_t submit_timeout_ns = 120'000'000'000ull;  // a submission that takes longer is an error
  bool texel_buffers = true;         // false: the conv families use their storage-buffer shaders only
  // On a CPU device, fix glibc's mmap/trim thresholds for the process once (see vk::DeviceOptions).
  bool tune_host_allocator = true;
  // Fault injection, for tests only (see vk::DeviceOptions): >= 0 makes that device-memory
  // allocation (0-based, counted per device) / that queue submission fail once.
  int64_t fail_allocation_after = -1;
  int64_t fail_submit_after = -1;
  std::filesystem::path pipeline_cache_dir;  // "" = ($XDG_CACHE_HOME or ~/.cache)/vilrt; "-" = off
  std::vector<plan::KernelKind> cpu_kinds;   // kinds forced onto the CPU (tests, bisecting)
  bool timestamps = true;            // per-kernel timestamp queries when profiling
  bool trace = false;                // debugging: one submission per kernel, each timed and printed
  // With trace on a host-visible arena: called after each kernel with the device arena's bytes.
  std::function<void(uint32_t kernel, const uint8_t* arena)> on_kernel;
};

// Options a backend gets at availability() / supports() / prepare(): the engine's, per engine.
struct BackendOptions {
  int threads = 0;          // worker threads for CPU work; 0 = one per hardware core
  bool profile = false;     // contexts will pass a RunProfile
  // FallbackPolicy::Strict: a kernel this backend can run only through its reference fallback is
  // refused at prepare (Error(Unsupported) naming the kernel), as an unsupported kernel is.
  bool strict = false;
  bool huge_pages = true;   // EngineOptions::huge_pages: large scratch blocks on huge pages
  CpuOptions cpu;
  VulkanOptions vulkan;
};

// What preparing one segment cost (Engine::prepare_stats(), one per segment, in plan order).
struct PrepareStats {
  std::string backend;              // "cpu", "vulkan"
  uint32_t first = 0, last = 0;     // the segment's kernels [first, last)
  double seconds = 0;               // the whole prepare() (measured by the Engine)
  double pipeline_seconds = 0;      // device backends: creating pipelines
  size_t pipelines = 0;             // device backends: pipelines on the device after this segment
  std::string pipeline_cache = "";  // device backends: "disabled", "miss", "hit", "rejected"
  std::string cache_file;           // device backends: the pipeline-cache file ("" = none)
  // device backends: why the cache file was rejected, or could not be written ("" = nothing to
  // say); the engine runs either way (a bad or unwritable cache only costs pipeline compiles).
  std::string cache_note;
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
  // Backend-specific preparation figures (pipelines, cache); the Engine adds backend, range, seconds.
  virtual PrepareStats prepare_stats() const { return {}; }
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual const char* name() const = 0;
  virtual Availability availability(const BackendOptions& opts) const = 0;
  // Whether this backend, configured by `opts`, can run plan kernel k; when not, *why says what is missing.
  virtual bool supports(const plan::Plan& p, uint32_t k, const BackendOptions& opts, std::string* why) const = 0;
  // Prepares kernels [first, last) of the plan. Called once per segment at engine load.
  virtual std::unique_ptr<PreparedSegment> prepare(const plan::Plan& p, uint32_t first, uint32_t last,
                                                   const SegmentIo& io, const BackendOptions& opts) const = 0;
};

}  // namespace vilrt::rt
