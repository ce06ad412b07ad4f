// Engine: plan verification, backend selection with fallback, segmenting, preparation, logging.
#include "vilrt/runtime/engine.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <thread>

#include "vilrt/error.h"
#include "vilrt/runtime/fallback.h"
#include "vilrt/runtime/registry.h"

namespace vilrt::rt {

const char* to_string(CpuIsa isa) noexcept {
  switch (isa) {
    case CpuIsa::Auto: return "auto";
    case CpuIsa::Scalar: return "scalar";
    case CpuIsa::Avx2: return "avx2";
    case CpuIsa::Avx512: return "avx512";
    case CpuIsa::Neon: return "neon";
    case CpuIsa::NeonFp16: return "neon-fp16";
  }
  return "?";
}

bool parse_cpu_isa(std::string_view name, CpuIsa& out) noexcept {
  for (CpuIsa i : {CpuIsa::Auto, CpuIsa::Scalar, CpuIsa::Avx2, CpuIsa::Avx512, CpuIsa::Neon, CpuIsa::NeonFp16})
    if (name == to_string(i)) {
      out = i;
      return true;
    }
  return false;
}

namespace {

std::string names_list(const std::vector<TensorInfo>& v) {
  std::string s;
  for (const auto& t : v) s += (s.empty() ? "'" : ", '") + t.name + "' (" + shape_str(t.shape) + ")";
  return s;
}

// Refuses a plan whose memory need exceeds EngineOptions::max_memory_bytes (checked once before any
// backend allocates, from the plan's own numbers, and once after preparation, from the backends').
void check_budget(const EngineOptions& o, const plan::Plan& p, uint64_t need, const char* what) {
  if (o.max_memory_bytes && need > o.max_memory_bytes)
    fail(ErrorCategory::InvalidArgument, "plan '{}' needs {} bytes ({:.1f} MiB: {}), more than EngineOptions::max_memory_bytes = {} bytes ({:.1f} MiB)",
         p.model_name, need, double(need) / 1048576.0, what, o.max_memory_bytes, double(o.max_memory_bytes) / 1048576.0);
}

BackendOptions backend_options(const EngineOptions& o) {
  BackendOptions b;
  b.threads = o.threads;
  b.profile = o.profile;
  b.strict = o.fallback == FallbackPolicy::Strict;
  b.huge_pages = o.huge_pages;
  b.cpu = o.cpu;
  b.vulkan = o.vulkan;
  return b;
}

// The options that shape the engine, for its configuration line (what describe() of a segment
// does not already say).
// bf16 is the effective setting: the option, or a plan compiled with --precision bf16.
std::string options_summary(const EngineOptions& o, const plan::Plan& p, const std::vector<std::string>& backends) {
  const char* bf16 = o.cpu.bf16 ? "on" : p.bf16 ? "on (the plan's precision)" : "off";
  std::string s = fmt::format("fallback {}, huge pages {}, cpu: isa {}, bf16 {}, fuse {}",
                              o.fallback == FallbackPolicy::Strict ? "strict" : "allow-cpu", o.huge_pages ? "advised" : "off",
                              to_string(o.cpu.isa), bf16, o.cpu.fuse ? "on" : "off");
  if (std::find(backends.begin(), backends.end(), "vulkan") == backends.end()) return s;
  const VulkanOptions& v = o.vulkan;
  std::string kinds;
  for (auto k : v.cpu_kinds) kinds += fmt::format("{}{}", kinds.empty() ? "" : ",", plan::kernel_kind_name(k));
  s += fmt::format("; vulkan options: device {}, validation {}, texel buffers {}, tune host allocator {}, pipeline cache dir {}, "
                   "timestamps {}, trace {}{}{}",
                   v.device_index >= 0 ? std::to_string(v.device_index) : v.device_name.empty() ? "best" : "'" + v.device_name + "'",
                   v.validation ? (v.require_validation ? "required" : "on") : "off", v.texel_buffers ? "on" : "off",
                   v.tune_host_allocator ? "on" : "off",
                   v.pipeline_cache_dir.empty() ? "default" : v.pipeline_cache_dir == "-" ? "off" : v.pipeline_cache_dir.string(),
                   v.timestamps ? "on" : "off", v.trace ? "on" : "off", kinds.empty() ? "" : ", cpu kinds " + kinds,
                   v.loader_library.empty() ? "" : ", loader " + v.loader_library);
  return s;
}

}  // namespace

std::shared_ptr<const Engine> Engine::load(const std::filesystem::path& file, const EngineOptions& opts) {
  std::ifstream f(file, std::ios::binary);
  if (!f) fail(ErrorCategory::Io, "cannot open plan file '{}'", file.string());
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) fail(ErrorCategory::Io, "cannot read plan file '{}'", file.string());
  plan::Plan p = plan::deserialize(bytes, file.string());  // every check, the file checksum included
  const uint64_t h = plan::content_hash(p);                  // the same value Engine::create computes
  std::shared_ptr<Engine> e(new Engine(std::move(p), opts, h));
  e->build();
  return e;
}

std::shared_ptr<const Engine> Engine::create(plan::Plan p, const EngineOptions& opts) {
  plan::verify(p);
  // Hashes the structure and the weight blob in place: no serialized copy of the weights.
  const uint64_t h = plan::content_hash(p);
  std::shared_ptr<Engine> e(new Engine(std::move(p), opts, h));
  e->build();
  return e;
}

Engine::Engine(plan::Plan p, const EngineOptions& opts, uint64_t hash) : plan_(std::move(p)), opts_(opts), plan_hash_(hash) {}
Engine::~Engine() { prepared_.clear(); }

void Engine::build() {
  if (opts_.threads < 0) fail(ErrorCategory::InvalidArgument, "EngineOptions::threads = {} (0 = all cores, or a positive count)", opts_.threads);
  if (opts_.threads == 0) opts_.threads = int(std::max(1u, std::thread::hardware_concurrency()));
  check_budget(opts_, plan_, plan_.memory.arena_bytes + plan_.weights.size(), "arena + plan weights");
  for (const auto& t : plan_.inputs) inputs_.push_back({t.name, t.shape, ElementType::F32, t.binding});
  for (const auto& t : plan_.outputs) outputs_.push_back({t.name, t.shape, ElementType::F32, t.binding});

  const BackendOptions bopts = backend_options(opts_);
  std::string want = opts_.backend;
  if (want == "auto") want = plan::to_string(plan_.backend);
  const Backend* primary = find_backend(want);
  if (!primary) {
    std::string known;
    for (const auto& b : backend_table()) known += (known.empty() ? "" : ", ") + b.name + (b.built ? "" : " (not built)");
    if (opts_.fallback == FallbackPolicy::Strict || want != "vulkan")
      fail(ErrorCategory::InvalidArgument, "backend '{}' is not in this build (backends: {})", want, known);
    fallback_note_ = fmt::format("backend '{}' is not in this build; running on cpu", want);
    primary = find_backend("cpu");
  } else {
    const Availability av = primary->availability(bopts);
    if (!av.available) {
      if (opts_.fallback == FallbackPolicy::Strict || std::string(primary->name()) == "cpu")
        fail(ErrorCategory::Device, "backend '{}' is unavailable: {}{}", want, av.reason,
             std::string(primary->name()) == "cpu" ? "" : " (EngineOptions::fallback = AllowCpu runs the plan on the CPU instead)");
      fallback_note_ = fmt::format("backend '{}' is unavailable ({}); running on cpu", want, av.reason);
      primary = find_backend("cpu");
    }
  }
  if (!primary) fail(ErrorCategory::Internal, "the cpu backend is missing from this build");
  backends_.push_back(primary);
  backend_names_.push_back(primary->name());
  const Backend* cpu = std::string(primary->name()) == "cpu" ? primary : find_backend("cpu");
  if (cpu && cpu != primary) {
    const Availability av = cpu->availability(bopts);
    if (!av.available) fail(ErrorCategory::Device, "cpu backend unavailable: {}", av.reason);
  } else if (cpu) {
    const Availability av = cpu->availability(bopts);
    if (!av.available) fail(ErrorCategory::Device, "cpu backend unavailable: {}", av.reason);
  }

  // Per-kernel assignment.
  const uint32_t nk = uint32_t(plan_.kernels.size());
  kernel_backend_.assign(nk, 0);
  fallback_kernels_ = unsupported_kernels(*primary, plan_, bopts);  // the list `vilrt inspect` prints (fallback.h)
  std::string unsupported, on_cpu;
  const size_t n_unsupported = fallback_kernels_.size();
  for (size_t i = 0; i < n_unsupported; ++i) {
    const KernelFallback& f = fallback_kernels_[i];
    if (i < 8) on_cpu += fmt::format("{}{} '{}' ({})", i ? "; " : "", f.index, f.name, f.reason);
    if (opts_.fallback == FallbackPolicy::Strict || !cpu || cpu == primary) {
      unsupported += fmt::format("\n  kernel {} '{}' ({}): {}", f.index, f.name, plan::kernel_kind_name(f.kind), f.reason);
      continue;
    }
    std::string why_cpu;
    if (!cpu->supports(plan_, f.index, bopts, &why_cpu))
      unsupported += fmt::format("\n  kernel {} '{}' ({}): {}; cpu: {}", f.index, f.name, plan::kernel_kind_name(f.kind), f.reason, why_cpu);
    if (backends_.size() == 1) { backends_.push_back(cpu); backend_names_.push_back(cpu->name()); }
    kernel_backend_[f.index] = 1;
  }
  if (!unsupported.empty())
    fail(ErrorCategory::Unsupported, "backend '{}' cannot run {} kernel(s) of the plan{}:{}", primary->name(), n_unsupported,
         opts_.fallback == FallbackPolicy::Strict ? " (FallbackPolicy::Strict)" : "", unsupported);
  if (backends_.size() > 1 && fallback_note_.empty())
    fallback_note_ = fmt::format("{} kernel(s) on cpu (not supported by {}): {}{}", n_unsupported, primary->name(), on_cpu,
                                 n_unsupported > 8 ? fmt::format("; ... {} more", n_unsupported - 8) : "");

  // Segments and the bindings crossing their boundaries.
  std::vector<int> producer_seg(plan_.bindings.size(), -1);  // -1: plan input / never written
  auto root = [&](uint32_t b) {
    while (plan_.bindings[b].view_of >= 0) b = uint32_t(plan_.bindings[b].view_of);
    return b;
  };
  for (uint32_t k = 0; k < nk;) {
    Segment s;
    s.first = k;
    s.backend = kernel_backend_[k];
    while (k < nk && kernel_backend_[k] == s.backend) ++k;
    s.last = k;
    segments_.push_back(std::move(s));
  }
  for (size_t si = 0; si < segments_.size(); ++si)
    for (uint32_t k = segments_[si].first; k < segments_[si].last; ++k)
      for (uint32_t o : plan_.kernels[k].outputs) producer_seg[root(o)] = int(si);
  for (size_t si = 0; si < segments_.size(); ++si) {
    Segment& s = segments_[si];
    std::vector<bool> in(plan_.bindings.size(), false), out(plan_.bindings.size(), false);
    for (uint32_t k = s.first; k < s.last; ++k)
      for (const auto& op : plan_.kernels[k].operands)
        if (op.type == plan::Operand::Type::Binding && producer_seg[root(op.index)] != int(si)) in[root(op.index)] = true;
    for (size_t sj = si + 1; sj < segments_.size(); ++sj)
      for (uint32_t k = segments_[sj].first; k < segments_[sj].last; ++k)
        for (const auto& op : plan_.kernels[k].operands)
          if (op.type == plan::Operand::Type::Binding && producer_seg[root(op.index)] == int(si)) out[root(op.index)] = true;
    for (const auto& t : plan_.outputs)
      if (producer_seg[root(t.binding)] == int(si)) out[root(t.binding)] = true;
    for (uint32_t b = 0; b < in.size(); ++b) {
      if (in[b]) s.io.host_inputs.push_back(b);
      if (out[b]) s.io.host_outputs.push_back(b);
    }
  }
  for (const auto& s : segments_) {
    const auto t0 = std::chrono::steady_clock::now();
    prepared_.push_back(backends_[s.backend]->prepare(plan_, s.first, s.last, s.io, bopts));
    PrepareStats st = prepared_.back()->prepare_stats();
    st.backend = backend_names_[s.backend];
    st.first = s.first;
    st.last = s.last;
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    prepare_stats_.push_back(std::move(st));
  }
  check_budget(opts_, plan_, context_bytes() + weight_bytes(), "arena + scratch + I/O buffers + backend weights");
  if (opts_.log_config) {
    if (!fallback_note_.empty()) spdlog::warn("vilrt: {}", fallback_note_);
    spdlog::info("vilrt: {}", describe());
  }
}

std::string Engine::describe() const {
  std::string segs;
  for (size_t i = 0; i < prepared_.size(); ++i) segs += (i ? "; " : "") + prepared_[i]->describe();
  return fmt::format("engine: plan '{}' ({} kernels, {}{}), backend {}{}, {} thread(s), arena {:.1f} MiB, weights {:.1f} MiB, profile {}, "
                     "{} [{}]",
                     plan_.model_name, plan_.kernels.size(), plan::precision_name(plan_), "", backend_names_[0],
                     backend_names_.size() > 1 ? " + cpu fallback" : "", opts_.threads, double(arena_bytes()) / 1048576.0,
                     double(weight_bytes()) / 1048576.0, opts_.profile ? "on" : "off", options_summary(opts_, plan_, backend_names_), segs);
}

uint64_t Engine::weight_bytes() const {
  uint64_t s = 0;
  for (const auto& p : prepared_) s += p->weight_bytes();
  return s;
}

uint64_t Engine::context_bytes() const {
  uint64_t s = arena_bytes();
  for (const auto& p : prepared_) s += p->context_scratch_bytes();
  for (const auto& t : inputs_) s += uint64_t(numel(t.shape)) * 4;
  return s;
}

double Engine::total_macs() const {
  double m = 0;
  for (const auto& k : plan_.kernels) m += k.macs;
  return m;
}

size_t Engine::input_index(std::string_view name) const {
  for (size_t i = 0; i < inputs_.size(); ++i)
    if (inputs_[i].name == name) return i;
  fail(ErrorCategory::InvalidArgument, "'{}' is not an input of plan '{}'; its inputs are {}", name, plan_.model_name, names_list(inputs_));
}

size_t Engine::output_index(std::string_view name) const {
  for (size_t i = 0; i < outputs_.size(); ++i)
    if (outputs_[i].name == name) return i;
  fail(ErrorCategory::InvalidArgument, "'{}' is not an output of plan '{}'; its outputs are {}", name, plan_.model_name, names_list(outputs_));
}

std::unique_ptr<ExecutionContext> Engine::create_context() const {
  return std::unique_ptr<ExecutionContext>(new ExecutionContext(shared_from_this()));
}

}  // namespace vilrt::rt
