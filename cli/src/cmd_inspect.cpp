// vilrt inspect MODEL — inputs, outputs, op histogram, parameters per part, GMACs. On a plan: its
// kernels and buffers, then for each device backend which kernels it would send to the CPU and why.
#include <fmt/core.h>

#include "commands.h"
#include "model_io.h"
#include "vilrt/plan/plan.h"
#include "vilrt/error.h"
#include "vilrt/ir/stats.h"
#include "vilrt/runtime/fallback.h"
#include "vilrt/runtime/registry.h"

namespace vilrt::cli {

namespace {
struct InspectArgs { std::string model, shapes, backend; bool nodes = false; };

// The backends to report: every device backend of the table, or the one --backend names.
std::vector<std::string> report_backends(const std::string& only) {
  std::vector<std::string> names;
  std::string known;
  for (const auto& b : rt::backend_table()) {
    known += (known.empty() ? "" : ", ") + b.name;
    if (only.empty() ? b.name != "cpu" : b.name == only) names.push_back(b.name);
  }
  if (names.empty()) fail(ErrorCategory::InvalidArgument, "--backend '{}' is not a backend of this build's table ({})", only, known);
  return names;
}

// Per backend: unavailable, or the kernels it would send to the CPU with the reasons and a summary
// line (runtime/core fallback.h).
void print_fallback(const plan::Plan& p, const std::vector<std::string>& names) {
  fmt::print("\nbackends (kernels each would send to the CPU)\n");
  for (const auto& n : names) fmt::print("{}", rt::format_fallback_report(rt::fallback_report(p, n)));
}

void inspect(const InspectArgs& a) {
  if (is_plan_file(a.model)) {
    const auto names = report_backends(a.backend);
    const plan::Plan p = plan::load_plan(a.model);
    fmt::print("{}", plan::describe_plan(p));
    print_fallback(p, names);
    return;
  }
  if (!a.backend.empty())
    fail(ErrorCategory::InvalidArgument, "--backend applies to plan files; '{}' is a model (compile it first)", a.model);
  ir::Graph g = load_model(a.model, a.shapes);
  fmt::print("model     {}\n", a.model);
  fmt::print("name      {} (producer: {}, ir_version {})\n", g.name.empty() ? "-" : g.name,
             g.producer.empty() ? "-" : g.producer, g.ir_version);
  for (const auto& in : g.inputs) fmt::print("input     {:10s} {} {}\n", in.name, ir::to_string(in.dtype), shape_str(in.shape));
  for (const auto& o : g.outputs) fmt::print("output    {:10s} float32 {}\n", o, shape_str(g.shape_of(o)));
  for (const auto& o : g.training_outputs) fmt::print("train-out {:10s} float32 {} (training only)\n", o, shape_str(g.shape_of(o)));
  const auto hist = ir::op_histogram(g);
  size_t training = 0;
  for (const auto& n : g.nodes) training += n.training_only;
  fmt::print("\nnodes     {} ({} training-only)\n", g.nodes.size(), training);
  for (const auto& [op, n] : hist) fmt::print("  {:20s} {:6d}\n", op, n);
  const auto p = ir::count_params(g);
  fmt::print("\nparameters {:>12L}  ({:.2f}M)\n", p.total, double(p.total) / 1e6);
  for (const auto& [part, n] : p.by_part) fmt::print("  {:18s} {:>12}  ({:.3f}M)\n", part, n, double(n) / 1e6);
  const auto m = ir::count_macs(g);
  fmt::print("\nGMACs      {:.3f}  (conv/linear {:.3f}; fvcore convention, inference nodes only)\n", m.total / 1e9,
             m.conv_linear / 1e9);
  for (const auto& [op, v] : m.by_op) fmt::print("  {:18s} {:10.4f}\n", op, v / 1e9);
  if (!g.metadata.empty()) {
    fmt::print("\nmetadata\n");
    for (const auto& [k, v] : g.metadata) fmt::print("  {}: {}\n", k, v);
  }
  if (a.nodes) {
    fmt::print("\n");
    for (size_t i = 0; i < g.nodes.size(); ++i) {
      const auto& n = g.nodes[i];
      fmt::print("{:5d} {:18s} {:44s} -> {}{}\n", i, ir::op_name(n.op), n.name, shape_str(g.shape_of(n.outputs[0])),
                 n.training_only ? "  [training]" : "");
    }
  }
}
}  // namespace

void add_inspect(CLI::App& app) {
  auto a = std::make_shared<InspectArgs>();
  auto* c = app.add_subcommand("inspect", "Describe a model (.vgraph or .onnx: I/O, ops, parameters, GMACs) or a plan (kernels, buffers)");
  c->add_option("model", a->model, "model file")->required();
  c->add_flag("--nodes", a->nodes, "also list every node with its output shape");
  c->add_option("--backend", a->backend, "plan: report only this backend (cpu | vulkan); default every device backend");
  add_shapes_option(c, a->shapes);
  c->callback([a] { inspect(*a); });
}

}  // namespace vilrt::cli
