// vilrt export-litevilnet --height H --width W -o FILE — writes the built-in model as .vgraph.
#include <fmt/core.h>

#include "commands.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/ir/stats.h"
#include "vilrt/models/litevilnet.h"

namespace vilrt::cli {

namespace {
struct ExportArgs {
  models::LiteViLNetOptions opts;
  std::string out, weights;
};
}  // namespace

void add_export_litevilnet(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  auto* c = app.add_subcommand("export-litevilnet", "Write the built-in LiteViLNet as a .vgraph model");
  c->add_option("--height", a->opts.height, "input height (multiple of 32)")->default_val(384);
  c->add_option("--width", a->opts.width, "input width (multiple of 32)")->default_val(1248);
  c->add_option("--seed", a->opts.seed, "seed of the deterministic weights")->default_val(0);
  c->add_option("--weights", a->weights, "load weights from a vilrt-weights dump (models/python/export_weights.py)");
  c->add_flag("!--no-aux", a->opts.with_aux, "leave the training-only aux heads out");
  c->add_option("-o,--output", a->out, "output .vgraph file")->required();
  c->callback([a] {
    ir::Graph g = models::build_litevilnet(a->opts);
    if (!a->weights.empty()) models::load_weight_dump(g, a->weights);
    ir::save(g, a->out);
    const auto p = ir::count_params(g);
    fmt::print("wrote {} (LiteViLNet {}x{}, {} nodes, {:.2f}M parameters, weights: {})\n", a->out, a->opts.height,
               a->opts.width, g.nodes.size(), double(p.total) / 1e6,
               a->weights.empty() ? fmt::format("seed {}", a->opts.seed) : a->weights);
  });
}

}  // namespace vilrt::cli
