// vilrt import MODEL.onnx -o FILE.vgraph — ONNX to the vilrt graph IR.
#include <fmt/core.h>

#include "commands.h"
#include "model_io.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/ir/stats.h"

namespace vilrt::cli {

void add_import(CLI::App& app) {
  struct Args { std::string in, out, shapes; };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("import", "Import an ONNX model into a .vgraph file");
  c->add_option("model", a->in, "ONNX model")->required();
  c->add_option("-o,--output", a->out, "output .vgraph file")->required();
  add_shapes_option(c, a->shapes);
  c->callback([a] {
    ir::Graph g = load_model(a->in, a->shapes);
    ir::save(g, a->out);
    fmt::print("wrote {} ({} nodes, {} weights, {:.2f}M parameters)\n", a->out, g.nodes.size(), g.weights.size(),
               double(ir::count_params(g).total) / 1e6);
  });
}

}  // namespace vilrt::cli
