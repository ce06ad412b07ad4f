// vilrt run MODEL --load-inputs name:FILE,... --dump-outputs DIR — one inference with raw float32
// inputs (trtexec --loadInputs style). Inputs not given are seeded random. A model runs on the
// reference executor; a plan runs on the plan executor (--backend reference, the default) or through
// the runtime Engine on --backend cpu | vulkan (--fallback strict refuses a plan with kernels the
// backend cannot run, naming them), printing which backend ran each segment.
#include <fmt/core.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "commands.h"
#include "model_io.h"
#include "vilrt/error.h"
#include "vilrt/plan_exec/plan_executor.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::cli {

namespace {
struct RunArgs {
  std::string model, load_inputs, dump_dir, shapes, backend = "reference", fallback = "allow", cpu_kinds;
  uint64_t seed = 1;
  bool aux = false;
  int threads = 0, device = -1;
};

std::map<std::string, std::string> parse_bindings(const std::string& spec) {
  std::map<std::string, std::string> r;
  size_t pos = 0;
  while (pos < spec.size()) {
    size_t end = spec.find(',', pos);
    if (end == std::string::npos) end = spec.size();
    const std::string item = spec.substr(pos, end - pos);
    const size_t colon = item.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == item.size())
      fail(ErrorCategory::InvalidArgument, "--load-inputs: '{}' is not NAME:FILE", item);
    r[item.substr(0, colon)] = item.substr(colon + 1);
    pos = end + 1;
  }
  return r;
}

struct InputSpec { std::string name; Shape shape; };

std::map<std::string, Tensor> make_inputs(const RunArgs& a, const std::vector<InputSpec>& specs) {
  const auto files = parse_bindings(a.load_inputs);
  for (const auto& [name, f] : files) {
    bool known = false;
    for (const auto& s : specs) known |= s.name == name;
    if (!known) fail(ErrorCategory::InvalidArgument, "--load-inputs: '{}' is not an input of '{}'", name, a.model);
  }
  std::map<std::string, Tensor> inputs;
  uint64_t seed = a.seed;
  for (const auto& in : specs) {
    if (auto it = files.find(in.name); it != files.end()) {
      inputs[in.name] = load_raw_f32(it->second, in.shape);
      fmt::print("input  {:8s} {} <- {}\n", in.name, shape_str(in.shape), it->second);
    } else {
      Tensor t(in.shape);
      fill_uniform(t, seed++, -1.f, 1.f);
      inputs[in.name] = std::move(t);
      fmt::print("input  {:8s} {} <- seeded uniform[-1,1) (seed {})\n", in.name, shape_str(in.shape), seed - 1);
    }
  }
  return inputs;
}

std::vector<plan::KernelKind> parse_kinds(const std::string& spec) {
  std::vector<plan::KernelKind> v;
  size_t pos = 0;
  while (pos < spec.size()) {
    size_t end = spec.find(',', pos);
    if (end == std::string::npos) end = spec.size();
    const std::string name = spec.substr(pos, end - pos);
    const auto k = plan::kernel_kind_from_name(name);
    if (!k) fail(ErrorCategory::InvalidArgument, "--cpu-kinds: '{}' is not a kernel kind (e.g. Resize, GlobalQueryAttention)", name);
    v.push_back(*k);
    pos = end + 1;
  }
  return v;
}

// The plan through the runtime Engine on a/backend; prints the configuration and each segment's backend.
std::map<std::string, Tensor> run_engine(const RunArgs& a, plan::Plan p, const std::map<std::string, Tensor>& inputs) {
  rt::EngineOptions eo;
  eo.backend = a.backend;
  eo.threads = a.threads;
  eo.fallback = a.fallback == "strict" ? rt::FallbackPolicy::Strict : rt::FallbackPolicy::AllowCpu;
  eo.log_config = false;  // printed below, on stdout
  eo.vulkan.device_index = a.device;
  eo.vulkan.cpu_kinds = parse_kinds(a.cpu_kinds);
  auto engine = rt::Engine::create(std::move(p), eo);
  fmt::print("{}\n", engine->describe());
  if (!engine->fallback_note().empty()) fmt::print("fallback: {}\n", engine->fallback_note());
  const auto& names = engine->backend_names();
  for (const auto& s : engine->segments())
    fmt::print("segment kernels {}..{} ({} kernel(s)) ran on {}\n", s.first, s.last - 1, s.last - s.first, names.at(s.backend));
  for (const auto& f : engine->fallback_kernels())
    fmt::print("  kernel {} '{}' ({}) on cpu: {}\n", f.index, f.name, plan::kernel_kind_name(f.kind), f.reason);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : inputs) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  std::map<std::string, Tensor> out;
  for (const auto& o : engine->outputs()) out[o.name] = ctx->output_tensor(o.name);
  return out;
}

// --dump-outputs DIR is created and checked writable (a probe file created and removed) before the
// inference, so an unusable directory fails at once instead of after a long run.
void prepare_dump_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    fail(ErrorCategory::Io, "--dump-outputs '{}': cannot create the directory ({})", dir, ec ? ec.message() : "not a directory");
  const auto probe = std::filesystem::path(dir) / fmt::format(".vilrt-write-probe-{}", ::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) fail(ErrorCategory::Io, "--dump-outputs '{}': the directory is not writable ({})", dir, std::strerror(errno));
  ::close(fd);
  std::filesystem::remove(probe, ec);
}

void run(const RunArgs& a) {
  if (!a.dump_dir.empty()) prepare_dump_dir(a.dump_dir);
  std::map<std::string, Tensor> out;
  const auto t0 = std::chrono::steady_clock::now();
  std::string engine;
  if (a.fallback != "allow" && a.fallback != "strict")
    fail(ErrorCategory::InvalidArgument, "--fallback '{}': expected allow or strict", a.fallback);
  if (is_plan_file(a.model)) {
    plan::Plan p = plan::load_plan(a.model);
    std::vector<InputSpec> specs;
    for (const auto& in : p.inputs) specs.push_back({in.name, in.shape});
    const auto inputs = make_inputs(a, specs);
    if (a.backend == "reference") {
      engine = "plan executor";
      out = plan_exec::run_plan(p, inputs);
    } else {
      engine = "engine (" + a.backend + ")";
      out = run_engine(a, std::move(p), inputs);
    }
  } else {
    if (a.backend != "reference")
      fail(ErrorCategory::InvalidArgument, "--backend {} runs plan files; '{}' is a model (vilrt compile it first)", a.backend, a.model);
    ir::Graph g = load_model(a.model, a.shapes);
    std::vector<InputSpec> specs;
    for (const auto& in : g.inputs) specs.push_back({in.name, in.shape});
    const auto inputs = make_inputs(a, specs);
    ref::ExecOptions opts;
    opts.run_training_only = a.aux;
    engine = "reference executor";
    out = ref::Executor(g, opts).run(inputs);
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  fmt::print("{}: {:.1f} ms\n", engine, ms);
  // On a failed write, the outputs already written by this run are removed: no partial set is left.
  std::vector<std::filesystem::path> written;
  struct Cleanup {
    std::vector<std::filesystem::path>* files;
    bool done = false;
    ~Cleanup() {
      std::error_code ec;
      if (!done)
        for (const auto& f : *files)
          if (std::filesystem::is_regular_file(f, ec)) std::filesystem::remove(f, ec);
    }
  } cleanup{&written};
  for (const auto& [name, t] : out) {
    float mn = INFINITY, mx = -INFINITY;
    double sum = 0;
    for (float v : t.data) { mn = std::min(mn, v); mx = std::max(mx, v); sum += v; }
    fmt::print("output {:8s} {} min {:.5f} max {:.5f} mean {:.5f}", name, shape_str(t.shape), mn, mx, sum / double(t.size()));
    if (!a.dump_dir.empty()) {
      std::string fname = name;
      for (char& c : fname) if (c == '/' || c == ':') c = '_';
      const auto path = std::filesystem::path(a.dump_dir) / (fname + ".f32");
      written.push_back(path);
      save_raw_f32(path, t);
      fmt::print(" -> {}", path.string());
    }
    fmt::print("\n");
  }
  cleanup.done = true;
}
}  // namespace

void add_run(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  auto* c = app.add_subcommand("run", "Run one inference: a model on the reference executor, or a plan on a backend");
  c->add_option("model", a->model, "model (.vgraph, .onnx) or plan file")->required();
  c->add_option("--load-inputs", a->load_inputs, "NAME:FILE[,NAME:FILE] raw little-endian float32 inputs");
  c->add_option("--dump-outputs", a->dump_dir, "write each output as DIR/<name>.f32");
  c->add_option("--seed", a->seed, "seed for inputs not loaded from files")->default_val(1);
  c->add_flag("--aux", a->aux, "also compute the training-only outputs (aux heads)");
  c->add_option("--backend", a->backend, "plan: reference (the plan executor) | cpu | vulkan (the runtime engine)")
      ->check(CLI::IsMember({"reference", "cpu", "vulkan"}))
      ->default_val("reference");
  c->add_option("--fallback", a->fallback, "cpu | vulkan: allow (kernels the backend cannot run go to the CPU) | strict (refuse)")
      ->check(CLI::IsMember({"allow", "strict"}))
      ->default_val("allow");
  c->add_option("--threads", a->threads, "cpu | vulkan: CPU worker threads (0 = all cores)")->default_val(0);
  c->add_option("--device", a->device, "vulkan: physical device index (-1 = the best)")->default_val(-1);
  c->add_option("--cpu-kinds", a->cpu_kinds, "vulkan: KIND[,KIND] kernel kinds forced onto the CPU (bisecting)");
  add_shapes_option(c, a->shapes);
  c->callback([a] { run(*a); });
}

}  // namespace vilrt::cli
