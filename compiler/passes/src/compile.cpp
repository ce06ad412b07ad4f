#include "vilrt/compiler/compile.h"

#include <algorithm>
#include <chrono>

#include <xxhash.h>

#include "vilrt/error.h"
#include "vilrt/ir/stats.h"

namespace vilrt::compiler {

const char* compiler_version() { return "vilrt-compiler 0.1.0"; }

namespace {

// Streams a canonical encoding of the graph (everything serialize() writes, in the same order,
// each field length-prefixed) into xxh64: no 50 MB serialization just to hash it.
struct Hasher {
  XXH64_state_t* st = XXH64_createState();
  Hasher() { XXH64_reset(st, 0); }
  ~Hasher() { XXH64_freeState(st); }
  void bytes(const void* p, size_t n) { XXH64_update(st, p, n); }
  void u64(uint64_t v) { bytes(&v, 8); }
  void str(const std::string& s) { u64(s.size()); bytes(s.data(), s.size()); }
  void shape(const Shape& s) { u64(s.size()); bytes(s.data(), s.size() * sizeof(int64_t)); }
};

}  // namespace

uint64_t model_hash(const ir::Graph& g) {
  Hasher h;
  h.u64(g.ir_version);
  h.str(g.name);
  h.str(g.producer);
  h.u64(g.inputs.size());
  for (const auto& in : g.inputs) { h.str(in.name); h.shape(in.shape); }
  h.u64(g.outputs.size());
  for (const auto& o : g.outputs) h.str(o);
  h.u64(g.training_outputs.size());
  for (const auto& o : g.training_outputs) h.str(o);
  h.u64(g.weights.size());
  for (const auto& [name, w] : g.weights) {
    h.str(name);
    h.shape(w.shape);
    h.bytes(w.data.data(), w.data.size() * sizeof(float));
  }
  h.u64(g.nodes.size());
  for (const auto& n : g.nodes) {
    h.str(n.name);
    h.str(ir::op_name(n.op));
    h.u64(n.inputs.size());
    for (const auto& i : n.inputs) h.str(i);
    h.u64(n.outputs.size());
    for (const auto& o : n.outputs) h.str(o);
    h.u64(n.attrs.size());
    for (const auto& [k, v] : n.attrs) {
      h.str(k);
      h.u64(v.index());
      if (auto* p = std::get_if<int64_t>(&v)) h.u64(uint64_t(*p));
      else if (auto* p = std::get_if<float>(&v)) h.bytes(p, 4);
      else if (auto* p = std::get_if<std::vector<int64_t>>(&v)) h.shape(*p);
      else if (auto* p = std::get_if<std::vector<float>>(&v)) { h.u64(p->size()); h.bytes(p->data(), p->size() * 4); }
      else if (auto* p = std::get_if<std::string>(&v)) h.str(*p);
    }
    h.u64(n.training_only);
  }
  h.u64(g.metadata.size());
  for (const auto& [k, v] : g.metadata) { h.str(k); h.str(v); }
  return XXH64_digest(h.st);
}

namespace {

// The pipeline on g itself (verified).
void optimize_in_place(ir::Graph& g, const CompileOptions& opts, PassContext& ctx, std::vector<PassStats>* stats) {
  for (const auto& d : opts.disable_passes) {
    const auto& pl = default_pipeline();
    if (std::none_of(pl.begin(), pl.end(), [&](const Pass& p) { return d == p.name; }))
      fail(ErrorCategory::InvalidArgument, "unknown pass '{}' to disable", d);
  }
  std::vector<Pass> passes;
  for (const auto& p : default_pipeline())
    if (std::find(opts.disable_passes.begin(), opts.disable_passes.end(), p.name) == opts.disable_passes.end()) passes.push_back(p);
  auto s = run_passes(g, ctx, passes);
  if (stats) *stats = std::move(s);
  // Training-only nodes are never lowered, even with dead-code elimination disabled.
  g.nodes.erase(std::remove_if(g.nodes.begin(), g.nodes.end(), [](const ir::Node& n) { return n.training_only; }), g.nodes.end());
  g.training_outputs.clear();
  ir::verify(g);
}

}  // namespace

ir::Graph optimize(const ir::Graph& src, const CompileOptions& opts, PassContext& ctx, std::vector<PassStats>* stats) {
  ir::Graph g = src;
  ir::verify(g);
  optimize_in_place(g, opts, ctx, stats);
  return g;
}

CompileResult compile(const ir::Graph& src, const CompileOptions& opts_in) {
  CompileOptions opts = opts_in;
  if (opts.bf16) opts.fp16 = true;  // bf16 = FP16 storage + BF16 dot products
  const auto t0 = std::chrono::steady_clock::now();
  CompileResult r;
  CompileSummary& s = r.summary;
  ir::Graph g = src;
  ir::verify(g);
  s.model_name = g.name;
  for (const auto& n : g.nodes) (n.training_only ? s.nodes_training_only : s.nodes_before)++;
  s.ops_before = ir::op_histogram(g, false);
  s.gmacs = ir::count_macs(g).total / 1e9;
  // Every --fp32-node must name a source node.
  for (const auto& name : opts.fp32_nodes)
    if (std::none_of(g.nodes.begin(), g.nodes.end(), [&](const ir::Node& n) { return n.name == name; }))
      fail(ErrorCategory::InvalidArgument, "--fp32-node '{}' is not a node of the model", name);
  s.configuration = {
      fmt::format("backend: {}", plan::to_string(opts.backend)),
      fmt::format("precision: {}", !opts.bf16 ? (opts.fp16 ? "fp16 storage, fp32 arithmetic" : "fp32")
                                   : opts.bf16_all_convs ? "bf16 (fp16 storage, bf16 dot products where the CPU has them: every dense conv, for calibration)"
                                                         : "bf16 (fp16 storage, bf16 dot products where the CPU has them: convs from 32 output channels per group)"),
      fmt::format("layout: {}", (opts.layout == LayoutPolicy::Packed || (opts.layout == LayoutPolicy::Auto && opts.backend == plan::Backend::Vulkan)) ? "nc4hw4 (packed)" : "plain"),
      fmt::format("concat elimination: {}", opts.concat_elimination ? "on" : "off"),
      fmt::format("pad planes: {}", opts.pad_planes ? "on (cpu plain layout)" : "off"),
      fmt::format("memory reuse: {}, alignment {} bytes", opts.memory_reuse ? "on" : "off", opts.arena_alignment),
  };
  if (!opts.fp32_nodes.empty()) {
    std::string l;
    for (const auto& n : opts.fp32_nodes) l += (l.empty() ? "" : ", ") + n;
    s.configuration.push_back("fp32 nodes: " + l);
  }
  if (!opts.disable_passes.empty()) {
    std::string l;
    for (const auto& n : opts.disable_passes) l += (l.empty() ? "" : ", ") + n;
    s.configuration.push_back("disabled passes: " + l);
  }
  const uint64_t hash = model_hash(g);
  PassContext ctx;
  const auto t1 = std::chrono::steady_clock::now();
  optimize_in_place(g, opts, ctx, &s.passes);
  r.optimized = std::move(g);
  const auto t2 = std::chrono::steady_clock::now();
  s.nodes_after = r.optimized.nodes.size();
  s.ops_after = ir::op_histogram(r.optimized, false);
  r.plan = lower(r.optimized, ctx, opts, &s);
  r.plan.model_hash = hash;
  plan::verify(r.plan);
  const auto t3 = std::chrono::steady_clock::now();
  s.ms_passes = std::chrono::duration<double, std::milli>(t2 - t1).count();
  s.ms_lowering = std::chrono::duration<double, std::milli>(t3 - t2).count();
  s.ms_total = std::chrono::duration<double, std::milli>(t3 - t0).count();
  return r;
}

namespace {
std::string mb(uint64_t b) { return fmt::format("{:.2f} MB", double(b) / (1024.0 * 1024.0)); }
}  // namespace

std::string format_summary(const CompileResult& r, bool verbose) {
  const CompileSummary& s = r.summary;
  std::string o;
  o += fmt::format("compiled '{}' -> plan format {} ({})\n", s.model_name, r.plan.format_version, compiler_version());
  for (const auto& c : s.configuration) o += "  " + c + "\n";
  o += fmt::format("nodes: {} before ({} training-only dropped), {} after the passes, {} kernels\n", s.nodes_before,
                   s.nodes_training_only, s.nodes_after, s.kernels);
  o += "passes:\n";
  for (const auto& p : s.passes) {
    o += fmt::format("  {:<24} {:>4} rewrites  nodes {:>4} -> {:>4}  {:7.1f} ms\n", p.pass, p.rewrites, p.nodes_before, p.nodes_after, p.ms);
    const size_t show = verbose ? p.log.size() : std::min<size_t>(p.log.size(), 2);
    for (size_t i = 0; i < show; ++i) o += "      " + p.log[i].substr(p.log[i].find(": ") + 2) + "\n";
    if (show < p.log.size()) o += fmt::format("      ... {} more (--verbose lists all)\n", p.log.size() - show);
  }
  o += fmt::format("lowering: {} concats eliminated, {} views, {} reorders, {} fp32 kernels, {} padded-plane tensors\n",
                   s.concats_eliminated, s.views, s.reorders, s.fp32_kernels, s.padded_planes);
  if (verbose)
    for (const auto& l : s.lowering_log) o += "      " + l + "\n";
  o += "ops before:";
  for (const auto& [k, n] : s.ops_before) o += fmt::format(" {} {}", k, n);
  o += "\nops after: ";
  for (const auto& [k, n] : s.ops_after) o += fmt::format(" {} {}", k, n);
  o += "\nkernels:   ";
  for (const auto& [k, n] : s.kernels_by_kind) o += fmt::format(" {} {}", k, n);
  o += "\n";
  o += fmt::format("weights: {}\n", mb(s.weight_bytes));
  o += fmt::format("arena: {} peak vs {} without reuse ({:.1f}x smaller)\n", mb(s.arena_bytes), mb(s.no_reuse_bytes),
                   s.arena_bytes ? double(s.no_reuse_bytes) / double(s.arena_bytes) : 0.0);
  o += fmt::format("compute: {:.3f} GMACs\n", s.gmacs);
  o += fmt::format("time: {:.0f} ms (passes {:.0f} ms, lowering {:.0f} ms)\n", s.ms_total, s.ms_passes, s.ms_lowering);
  return o;
}

}  // namespace vilrt::compiler
