// Writes the seed corpus of the plan fuzz target (tests/plan/fuzz/corpus): repro-*.plan, plans that
// once got past verify() and crashed or misled a backend, and seed-*.plan, the small graphs of
// seed_graphs.h compiled for CPU / Vulkan, FP32 / FP16 (LiteViLNet itself is left out: its weights
// make a 32x64 plan 28 MB). Not part of the test suite; run by hand when the plan format changes:
// make_plan_fuzz_seeds OUT_DIR.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "../seed_graphs.h"

int main(int argc, char** argv) {
  using namespace vilrt;
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  auto save = [&](const ir::Graph& g, const std::string& tag, bool fp16, plan::Backend backend) {
    compiler::CompileOptions o;
    o.fp16 = fp16;
    o.backend = backend;
    plan::save_plan(compiler::compile(g, o).plan, out / ("seed-" + g.name + "-" + tag + ".plan"));
  };
  for (const auto& g : {vilrt::testing::seed_conv_relu(), vilrt::testing::seed_attention(), vilrt::testing::seed_data_movement()}) {
    save(g, "cpu", false, plan::Backend::Cpu);
    save(g, "cpu-fp16", true, plan::Backend::Cpu);
    save(g, "vulkan-fp16", true, plan::Backend::Vulkan);
  }
  // Reproducers of plans that once got past verify() (each re-sealed, so only verify() stops them).
  auto repro = [&](const ir::Graph& g, const std::string& tag, auto edit) {
    plan::Plan p = compiler::compile(g).plan;
    edit(p);
    auto bytes = plan::serialize(p);
    std::FILE* f = std::fopen((out / ("repro-" + tag + ".plan")).c_str(), "wb");
    if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) std::exit(1);
    std::fclose(f);
  };
  auto kernel = [](plan::Plan& p, plan::KernelKind k) -> plan::Kernel& {
    for (auto& kn : p.kernels)
      if (kn.kind == k) return kn;
    std::fprintf(stderr, "no %s kernel\n", plan::kernel_kind_name(k));
    std::exit(1);
  };
  using K = plan::KernelKind;
  const auto conv = vilrt::testing::seed_conv_relu(), attn = vilrt::testing::seed_attention(), dm = vilrt::testing::seed_data_movement();
  repro(conv, "huge-dim", [](plan::Plan& p) { p.bindings[p.kernels[0].outputs[0]].shape[0] = 72057594037927937; });
  repro(conv, "empty-pads", [&](plan::Plan& p) { kernel(p, K::Conv2d).attrs["pads"] = std::vector<int64_t>{}; });
  repro(attn, "layernorm-axis9", [&](plan::Plan& p) { kernel(p, K::LayerNorm).attrs["axis"] = int64_t(9); });
  repro(attn, "softmax-axis9", [&](plan::Plan& p) { kernel(p, K::Softmax).attrs["axis"] = int64_t(9); });
  repro(conv, "conv-kernel99", [&](plan::Plan& p) { kernel(p, K::Conv2d).conv.kernel_h = 99; });
  repro(conv, "conv-gelu-epilogue", [&](plan::Plan& p) { kernel(p, K::Conv2d).epilogue.activation = plan::Activation::Gelu; });
  repro(dm, "kernels-reversed", [](plan::Plan& p) { std::reverse(p.kernels.begin(), p.kernels.end()); });
  repro(dm, "kernel-no-inputs", [](plan::Plan& p) { p.kernels.back().operands.clear(); });
  repro(dm, "writes-graph-input", [](plan::Plan& p) { p.kernels[0].outputs[0] = p.inputs[0].binding; });
  repro(dm, "resize-scale-inf", [&](plan::Plan& p) {
    kernel(p, K::Resize).attrs["scales"] = std::vector<float>{1, 1, std::numeric_limits<float>::infinity(), 2};
  });
  repro(conv, "view-cycle", [](plan::Plan& p) { p.bindings[0].view_of = 1; p.bindings[1].view_of = 0; });
  return 0;
}
