// vilrt/runtime/engine.h — Engine (a loaded, verified, prepared plan) and ExecutionContext (one
// inference stream over it), in the manner of TensorRT's ICudaEngine / IExecutionContext.
//
//   auto engine = rt::Engine::load("litevilnet.plan", {.backend = "cpu", .threads = 2});
//   auto ctx = engine->create_context();           // one per thread
//   ctx->set_input("rgb", rt::ConstTensorView(rgb_ptr, {1, 3, 384, 1248}));  // zero-copy
//   ctx->set_input("geo", ...);
//   ctx->run();
//   std::span<const float> logits = ctx->output("logits");
//
// Ownership: Engine::load/create return shared_ptr<const Engine>; an Engine owns its plan and the
// backends' prepared state (repacked weights, pipelines). A context holds a shared_ptr to its Engine,
// so the Engine lives as long as any of its contexts. A context owns its arena, scratch and I/O
// buffers. Views given to set_input/set_output are borrowed until the next run() returns.
// Thread-safety: an Engine is immutable after load and may be shared by any number of threads;
// create_context() is thread-safe. An ExecutionContext is used by one thread at a time (one per
// thread); two contexts of one Engine may run concurrently (each backend segment's worker pool is
// per context).
// Hot path: run() does no allocation, no file I/O and no logging. Inputs are read in place when the
// caller's buffer is the plan's dense FP32 layout (always, for plan I/O) and outputs are written in
// place when bound with set_output(); otherwise the context's own buffers are used.
// Failure (vilrt::Error): load — Io (file), InvalidModel (plan verification), Unsupported (a kernel
// no selected backend runs, naming it), Device (backend unavailable under FallbackPolicy::Strict,
// forced CPU ISA missing), InvalidArgument (bad options, or the plan needs more than
// EngineOptions::max_memory_bytes). I/O calls — InvalidArgument naming the
// tensor with expected vs actual shape / dtype, or listing the valid names. run() — InvalidArgument
// when an input was never set; Device on device loss.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/backend.h"
#include "vilrt/runtime/fallback.h"
#include "vilrt/runtime/profile.h"
#include "vilrt/runtime/tensor_view.h"

namespace vilrt::rt {

enum class FallbackPolicy : uint8_t {
  AllowCpu,  // kernels (or a whole plan) the chosen backend cannot run go to the CPU backend; logged
  Strict,    // any such kernel, or an unavailable backend, is an Error
};

struct EngineOptions {
  // "auto": the plan's target backend (plan.backend); "cpu" / "vulkan": that one.
  std::string backend = "auto";
  int threads = 0;                 // CPU worker threads per context; 0 = one per hardware core
  FallbackPolicy fallback = FallbackPolicy::AllowCpu;
  bool profile = false;            // contexts record per-kernel times (RunProfile)
  CpuOptions cpu;                  // CPU backend knobs (ISA, BF16, fusion), backend.h
  VulkanOptions vulkan;            // Vulkan backend knobs (device, validation, pipeline cache ...), backend.h
  bool log_config = true;          // one info line with the effective configuration at load
  // Contexts' arenas and CPU scratch of 2 MiB and more on transparent huge pages where the OS grants
  // them (host_memory.h); false: ordinary pages.
  bool huge_pages = true;
  // Host memory one Engine and one context may need (arena + backend weights + scratch + I/O
  // buffers), as TensorRT's workspace limit: a plan needing more is refused at load / create with
  // InvalidArgument naming both numbers. 0 = no limit.
  uint64_t max_memory_bytes = uint64_t(8) << 30;
};

struct TensorInfo {
  std::string name;
  Shape shape;
  ElementType type = ElementType::F32;
  uint32_t binding = 0;
};

// A maximal run of consecutive plan kernels executed by one backend.
struct Segment {
  uint32_t first = 0, last = 0;   // kernels [first, last)
  uint8_t backend = 0;            // index into Engine::backend_names()
  SegmentIo io;
};

class ExecutionContext;

class Engine : public std::enable_shared_from_this<Engine> {
 public:
  static std::shared_ptr<const Engine> load(const std::filesystem::path& plan_file, const EngineOptions& opts = {});
  static std::shared_ptr<const Engine> create(plan::Plan plan, const EngineOptions& opts = {});
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  std::unique_ptr<ExecutionContext> create_context() const;

  const plan::Plan& plan() const { return plan_; }
  const std::vector<TensorInfo>& inputs() const { return inputs_; }
  const std::vector<TensorInfo>& outputs() const { return outputs_; }
  // Index into inputs()/outputs(); throws InvalidArgument listing the valid names.
  size_t input_index(std::string_view name) const;
  size_t output_index(std::string_view name) const;

  // Effective configuration.
  const EngineOptions& options() const { return opts_; }
  const std::string& primary_backend() const { return backend_names_.at(0); }
  const std::vector<std::string>& backend_names() const { return backend_names_; }  // [0] = primary
  const std::vector<Segment>& segments() const { return segments_; }
  // Backend index (into backend_names()) that runs each plan kernel.
  const std::vector<uint8_t>& kernel_backend() const { return kernel_backend_; }
  std::string describe() const;  // the configuration line logged at load
  // What preparing each segment cost (plan order): seconds, and for device backends pipelines and cache.
  const std::vector<PrepareStats>& prepare_stats() const { return prepare_stats_; }
  uint64_t arena_bytes() const { return plan_.memory.arena_bytes; }
  uint64_t weight_bytes() const;        // as held by the backends (repacked)
  uint64_t plan_weight_bytes() const { return plan_.weights.size(); }
  uint64_t context_bytes() const;       // arena + scratch + I/O buffers per context
  // plan::content_hash(): xxh3 of the plan's structure and weights; the same for a plan file and the
  // in-memory plan it was saved from.
  uint64_t plan_hash() const { return plan_hash_; }
  double total_macs() const;
  const std::string& fallback_note() const { return fallback_note_; }  // why CPU fallback happened, or ""
  // Kernels the primary backend cannot run (each with the reason), which went to the CPU backend;
  // the same list rt::fallback_report() gives `vilrt inspect`.
  const std::vector<KernelFallback>& fallback_kernels() const { return fallback_kernels_; }

 private:
  Engine(plan::Plan p, const EngineOptions& opts, uint64_t hash);
  void build();

  friend class ExecutionContext;
  plan::Plan plan_;
  EngineOptions opts_;
  uint64_t plan_hash_ = 0;
  std::vector<TensorInfo> inputs_, outputs_;
  std::vector<std::string> backend_names_;
  std::vector<const Backend*> backends_;
  std::vector<Segment> segments_;
  std::vector<uint8_t> kernel_backend_;
  std::vector<std::unique_ptr<PreparedSegment>> prepared_;
  std::vector<PrepareStats> prepare_stats_;
  std::string fallback_note_;
  std::vector<KernelFallback> fallback_kernels_;
};

class ExecutionContext {
 public:
  ~ExecutionContext();
  ExecutionContext(const ExecutionContext&) = delete;
  ExecutionContext& operator=(const ExecutionContext&) = delete;

  const Engine& engine() const { return *engine_; }

  // Borrows caller memory for an input (read in place, zero-copy). Checks name, shape and dtype.
  void set_input(std::string_view name, const ConstTensorView& view);
  // Copies into the context's own input buffer (the caller's memory is not retained).
  void copy_input(std::string_view name, const ConstTensorView& view);
  // The context's own input buffer (dense FP32) to fill in place; selects it for the next run.
  std::span<float> input_buffer(std::string_view name);
  // Borrows caller memory for an output, written in place by run().
  void set_output(std::string_view name, const TensorView& view);
  // After run(): the output's values (the caller's memory if bound with set_output, else the
  // context's own buffer, valid until the next run()).
  std::span<const float> output(std::string_view name) const;
  // Convenience (allocates): the output copied into a Tensor.
  Tensor output_tensor(std::string_view name) const;

  void run();

  // Per-kernel timings of the last run() while profiling is on (EngineOptions::profile sets the
  // initial state; set_profiling switches it, allocating the records once, outside run()).
  const RunProfile& profile() const { return profile_; }
  void set_profiling(bool on);
  bool profiling() const { return profiling_; }

 private:
  friend class Engine;
  explicit ExecutionContext(std::shared_ptr<const Engine> e);
  void rebind();

  std::shared_ptr<const Engine> engine_;
  uint8_t* arena_ = nullptr;                        // 64-byte aligned host arena
  std::vector<std::vector<float>> in_bufs_, out_bufs_;
  std::vector<const void*> in_ptrs_;                // active source of each input
  std::vector<float*> out_ptrs_;                    // active destination of each output
  std::vector<bool> in_zero_copy_, out_zero_copy_;  // whether the binding pointer is the caller's
  std::vector<uint8_t*> binding_ptrs_;              // host address of every binding
  std::vector<std::unique_ptr<SegmentContext>> seg_ctx_;
  bool ptrs_dirty_ = true;
  bool profiling_ = false;
  RunProfile profile_;
};

}  // namespace vilrt::rt
