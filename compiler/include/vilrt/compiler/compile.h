// vilrt/compiler/compile.h — model graph -> plan: graph passes, lowering, memory planning.
//
// compile() copies the graph, runs the pass pipeline (passes.h), lowers the result to a kernel list
// (kernel kinds, layouts with explicit reorders, reshape views, concat elimination, precision),
// plans the activation arena and packs the weights, and returns the plan with a summary the CLI
// prints (format_summary). Same graph + same options -> byte-identical plan.
//
// Thread-safety: compile() has no shared state; concurrent calls are safe.
// Failure: vilrt::Error(InvalidModel) if the graph does not verify, Unsupported for an op the
// lowering cannot express, InvalidArgument for a bad option (e.g. an unknown --fp32-node name),
// Internal for a compiler bug (a pass that breaks the graph).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vilrt/compiler/passes.h"
#include "vilrt/plan/plan.h"
#include "vilrt/ir/graph.h"

namespace vilrt::compiler {

enum class LayoutPolicy { Auto, Plain, Packed };  // Auto: Packed (NC4HW4) for Vulkan, Plain for CPU

struct CompileOptions {
  bool fp16 = false;                    // FP16 storage of weights and activations, FP32 arithmetic
  // Precision bf16 (implies fp16): recorded in the plan (Plan::bf16); the CPU runs the convs with BF16
  // dot products where it has them. FP32 islands: those of fp16 plus the conv that writes a graph
  // output, directly or through weightless one-input kernels such as a resize (the logits conv).
  bool bf16 = false;
  // bf16: which convs may take BF16 dot products (plan::Kernel::bf16). false: those with at least 32
  // output channels per group; true: every dense conv outside the FP32 islands (the candidates a
  // calibration, vilrt/api/calibrate.h, narrows down on real frames).
  bool bf16_all_convs = false;
  plan::Backend backend = plan::Backend::Cpu;
  std::vector<std::string> fp32_nodes;  // source node names kept FP32 under fp16 (--fp32-node)
  bool verbose = false;                 // format_summary lists every rewrite
  LayoutPolicy layout = LayoutPolicy::Auto;
  bool concat_elimination = true;
  // CPU plans (plain layout): a rank-4 activation whose channel planes would lie a multiple of 4 KiB
  // apart (H*W a multiple of 1024, e.g. 192x624) gets kPlanePadElements spare elements after each plane,
  // so that the streams of a conv's channels do not all map to the same L1 sets. Graph inputs and
  // outputs stay dense. Off by default: a dense 16 -> 16 1x1 at 192x624 runs 1.77x faster with its
  // planes off 4 KiB multiples (bench_cpu_kernels), but LiteViLNet's plan did not measurably gain on
  // the Zen 5 host (docs/bench.md, 2026-12-25); an option for CPUs with less associative L1 caches.
  bool pad_planes = false;
  bool memory_reuse = true;             // false: every buffer gets its own arena range
  uint32_t arena_alignment = 256;       // bytes; a power of two (Vulkan storage-buffer offsets)
  std::vector<std::string> disable_passes;  // pass names (passes.h default_pipeline) to skip
};

constexpr int64_t kPlanePadElements = 32;  // 128 B of FP32, 64 B of FP16

struct CompileSummary {
  std::string model_name;
  std::vector<std::string> configuration;  // the effective options, one "key: value" per line
  size_t nodes_before = 0;                 // source graph, inference nodes
  size_t nodes_training_only = 0;          // source graph, training-only nodes
  size_t nodes_after = 0;                  // optimised graph
  std::map<std::string, int64_t> ops_before, ops_after;
  std::vector<PassStats> passes;
  std::vector<std::string> lowering_log;
  size_t kernels = 0;
  std::map<std::string, int> kernels_by_kind;
  int reorders = 0, views = 0, concats_eliminated = 0, fp32_kernels = 0, padded_planes = 0;
  uint64_t weight_bytes = 0, arena_bytes = 0, no_reuse_bytes = 0;
  double gmacs = 0;  // source graph, fvcore convention
  double ms_passes = 0, ms_lowering = 0, ms_total = 0;
};

struct CompileResult {
  plan::Plan plan;
  ir::Graph optimized;  // the graph after the passes (what was lowered)
  CompileSummary summary;
};

CompileResult compile(const ir::Graph& g, const CompileOptions& opts = {});

// The graph passes alone (the default pipeline minus opts.disable_passes), on a copy of g.
ir::Graph optimize(const ir::Graph& g, const CompileOptions& opts, PassContext& ctx, std::vector<PassStats>* stats);

// Lowers an optimised graph to a plan (no passes). ctx supplies fused-node origins.
plan::Plan lower(const ir::Graph& optimized, const PassContext& ctx, const CompileOptions& opts, CompileSummary* summary);

// xxh64 of the graph's .vgraph serialization (the plan's model_hash).
uint64_t model_hash(const ir::Graph& g);

// The `vilrt compile` report: nodes before/after, per-pass rewrites, kernels by kind, weight MB,
// arena MB vs no-reuse, GMACs, time. verbose adds every rewrite line.
std::string format_summary(const CompileResult& r, bool verbose = false);

// The compiler's version string written into plans.
const char* compiler_version();

}  // namespace vilrt::compiler
