// vilrt compile MODEL -o FILE.plan [--precision fp32|fp16|bf16] [--fp16] [--backend cpu|vulkan] [--fp32-node NAME]... [--verbose]
#include <fmt/core.h>

#include "commands.h"
#include "model_io.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"

namespace vilrt::cli {

void add_compile(CLI::App& app) {
  struct Args {
    std::string in, out, shapes, backend = "cpu", layout = "auto", precision;
    compiler::CompileOptions opts;
    bool no_reuse = false;
  };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("compile", "Compile a model (.vgraph or .onnx) into an execution plan");
  c->add_option("model", a->in, "model file")->required();
  c->add_option("-o,--output", a->out, "output plan file")->required();
  c->add_option("--precision", a->precision,
                "fp32 | fp16 (FP16 storage, FP32 arithmetic, FP32 islands) | bf16 (fp16 plus BF16 dot products where the CPU has "
                "them; the logits conv stays FP32); recorded in the plan")
      ->check(CLI::IsMember({"fp32", "fp16", "bf16"}));
  c->add_flag("--fp16", a->opts.fp16, "the same as --precision fp16");
  c->add_option("--backend", a->backend, "target backend")->check(CLI::IsMember({"cpu", "vulkan"}))->default_val("cpu");
  c->add_option("--layout", a->layout, "activation layout: auto (nc4hw4 for vulkan, plain for cpu), plain, packed")
      ->check(CLI::IsMember({"auto", "plain", "packed"}))->default_val("auto");
  c->add_option("--fp32-node", a->opts.fp32_nodes, "keep this source node in FP32 (repeatable)");
  c->add_flag("--no-memory-reuse", a->no_reuse, "give every buffer its own arena range (debugging)");
  c->add_flag("-v,--verbose", a->opts.verbose, "list every rewrite");
  add_shapes_option(c, a->shapes);
  c->callback([a] {
    if (!a->precision.empty()) {
      if (a->opts.fp16 && a->precision == "fp32") fail(ErrorCategory::InvalidArgument, "--fp16 and --precision fp32 contradict each other");
      a->opts.fp16 = a->precision != "fp32";
      a->opts.bf16 = a->precision == "bf16";
    }
    a->opts.backend = a->backend == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu;
    a->opts.memory_reuse = !a->no_reuse;
    a->opts.layout = a->layout == "plain"    ? compiler::LayoutPolicy::Plain
                     : a->layout == "packed" ? compiler::LayoutPolicy::Packed
                                             : compiler::LayoutPolicy::Auto;
    const ir::Graph g = load_model(a->in, a->shapes);
    const auto r = compiler::compile(g, a->opts);
    plan::save_plan(r.plan, a->out);
    fmt::print("{}", compiler::format_summary(r, a->opts.verbose));
    fmt::print("wrote {}\n", a->out);
  });
}

}  // namespace vilrt::cli
