// vilrt run MODEL --load-inputs name:FILE,... --dump-outputs DIR — one inference on the reference
// executor with raw float32 inputs (trtexec --loadInputs style). Inputs not given are seeded random.
#include <fmt/core.h>

#include <chrono>
#include <filesystem>

#include "commands.h"
#include "model_io.h"
#include "vilrt/error.h"
#include "vilrt/reference/executor.h"

namespace vilrt::cli {

namespace {
struct RunArgs {
  std::string model, load_inputs, dump_dir;
  uint64_t seed = 1;
  bool aux = false;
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

void run(const RunArgs& a) {
  ir::Graph g = load_model(a.model);
  const auto files = parse_bindings(a.load_inputs);
  for (const auto& [name, f] : files)
    if (!g.is_input(name)) fail(ErrorCategory::InvalidArgument, "--load-inputs: '{}' is not an input of '{}'", name, a.model);
  std::map<std::string, Tensor> inputs;
  uint64_t seed = a.seed;
  for (const auto& in : g.inputs) {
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
  ref::ExecOptions opts;
  opts.run_training_only = a.aux;
  ref::Executor ex(g, opts);
  const auto t0 = std::chrono::steady_clock::now();
  const auto out = ex.run(inputs);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  fmt::print("reference executor: {:.1f} ms\n", ms);
  if (!a.dump_dir.empty()) std::filesystem::create_directories(a.dump_dir);
  for (const auto& [name, t] : out) {
    float mn = INFINITY, mx = -INFINITY;
    double sum = 0;
    for (float v : t.data) { mn = std::min(mn, v); mx = std::max(mx, v); sum += v; }
    fmt::print("output {:8s} {} min {:.5f} max {:.5f} mean {:.5f}", name, shape_str(t.shape), mn, mx, sum / double(t.size()));
    if (!a.dump_dir.empty()) {
      std::string fname = name;
      for (char& c : fname) if (c == '/' || c == ':') c = '_';
      const auto path = std::filesystem::path(a.dump_dir) / (fname + ".f32");
      save_raw_f32(path, t);
      fmt::print(" -> {}", path.string());
    }
    fmt::print("\n");
  }
}
}  // namespace

void add_run(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  auto* c = app.add_subcommand("run", "Run one inference of a model on the reference executor");
  c->add_option("model", a->model, "model file (.vgraph or .onnx)")->required();
  c->add_option("--load-inputs", a->load_inputs, "NAME:FILE[,NAME:FILE] raw little-endian float32 inputs");
  c->add_option("--dump-outputs", a->dump_dir, "write each output as DIR/<name>.f32");
  c->add_option("--seed", a->seed, "seed for inputs not loaded from files")->default_val(1);
  c->add_flag("--aux", a->aux, "also compute the training-only outputs (aux heads)");
  c->callback([a] { run(*a); });
}

}  // namespace vilrt::cli
