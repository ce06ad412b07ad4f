// bench_kernels — single kernels on the Vulkan device, each run N times after a warm-up: median
// kernel time (the engine's per-kernel profile, device timestamps) and GFLOP/s. Each kernel is a
// one-node graph lowered by the real compiler (every graph pass off but dead-code removal) to a
// one-kernel plan and run by the runtime engine on the Vulkan backend. Only timing; correctness is
// in tests/conformance.
//   bench_kernels [--runs 10] [--fp16] [--plain] [--no-texel]
// NC4HW4 tensors by default (the texel conv families); --plain uses dense NCHW (storage-buffer shaders),
// --no-texel turns the texel families off (VulkanOptions::texel_buffers).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/compiler/passes.h"
#include "vilrt/ir/graph.h"
#include "vilrt/runtime/engine.h"

using namespace vilrt;

namespace {
Tensor rnd(const Shape& s, uint64_t seed) {
  Tensor t(s);
  fill_uniform(t, seed, -1.f, 1.f);
  return t;
}
}  // namespace

int main(int argc, char** argv) {
  int runs = 10;
  bool fp16 = false;
  compiler::LayoutPolicy layout = compiler::LayoutPolicy::Packed;
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.fallback = rt::FallbackPolicy::Strict;
  eo.profile = true;
  eo.log_config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) runs = std::stoi(argv[++i]);
    else if (a == "--fp16") fp16 = true;
    else if (a == "--plain") layout = compiler::LayoutPolicy::Plain;
    else if (a == "--no-texel") eo.vulkan.texel_buffers = false;
    else { std::fprintf(stderr, "unknown argument %s\n", a.c_str()); return 2; }
  }
  compiler::CompileOptions co;
  co.backend = plan::Backend::Vulkan;
  co.fp16 = fp16;
  co.layout = layout;
  for (const auto& p : compiler::default_pipeline())
    if (std::string(p.name).rfind("dead-code", 0) != 0) co.disable_passes.push_back(p.name);
  struct C { const char* what; int64_t cin, cout, h, w, k, s, g; };
  const C cases[] = {
      {"pw 16->64 @192x624", 16, 64, 192, 624, 1, 1, 1},
      {"pw 64->64 @96x312", 64, 64, 96, 312, 1, 1, 1},
      {"pw 960->128 @12x39", 960, 128, 12, 39, 1, 1, 1},
      {"3x3 16->16 @192x624", 16, 16, 192, 624, 3, 1, 1},
      {"3x3 32->16 @192x624", 32, 16, 192, 624, 3, 1, 1},
      {"3x3 480->960 @12x39", 480, 960, 12, 39, 3, 1, 1},
      {"3x3 960->480 @12x39", 960, 480, 12, 39, 3, 1, 1},
      {"pw 480->960 @12x39", 480, 960, 12, 39, 1, 1, 1},
      {"dw3x3 64 @192x624", 64, 64, 192, 624, 3, 1, 64},
      {"dw3x3 s2 64 @192x624", 64, 64, 192, 624, 3, 2, 64},
      {"dw7x7 128 @12x39", 128, 128, 12, 39, 7, 1, 128},
  };
  for (const C& c : cases) {
    ir::Graph g;
    g.name = "bench_kernel";
    g.add_input("x", {1, c.cin, c.h, c.w});
    g.add_weight("w", rnd({c.cout, c.cin / c.g, c.k, c.k}, 2));
    g.add_weight("b", rnd({c.cout}, 3));
    const int64_t p = c.k / 2;
    g.add_output(g.add_node(ir::OpType::FusedConv, "conv", {"x", "w", "b"},
                            {{"group", c.g}, {"strides", std::vector<int64_t>{c.s, c.s}}, {"pads", std::vector<int64_t>{p, p, p, p}},
                             {"dilations", std::vector<int64_t>{1, 1}}, {"activation", std::string("relu")}}));
    ir::verify(g);
    const Tensor x = rnd({1, c.cin, c.h, c.w}, 1);
    const auto t0 = std::chrono::steady_clock::now();
    auto engine = rt::Engine::create(compiler::compile(g, co).plan, eo);
    auto ctx = engine->create_context();
    ctx->set_input("x", rt::ConstTensorView(x));
    const auto t1 = std::chrono::steady_clock::now();
    ctx->run();  // first run (lazy JIT on some drivers)
    const auto t2 = std::chrono::steady_clock::now();
    // the conv kernel (a plan may add reorders around it for the layout)
    uint32_t conv = 0;
    for (uint32_t k = 0; k < engine->plan().kernels.size(); ++k)
      if (plan::is_conv_kind(engine->plan().kernels[k].kind)) conv = k;
    std::vector<double> dt;
    for (int i = 0; i < runs; ++i) {
      ctx->run();
      const auto& r = ctx->profile().kernels.at(conv);
      dt.push_back(double(r.end_ns - r.start_ns) * 1e-6);
    }
    std::sort(dt.begin(), dt.end());
    const int64_t oh = (c.h + 2 * p - c.k) / c.s + 1, ow = (c.w + 2 * p - c.k) / c.s + 1;
    const double macs = double(c.cout) * (c.cin / c.g) * c.k * c.k * oh * ow;
    const double med = dt[dt.size() / 2];
    std::printf("%-24s %-5s prepare %7.1f ms first %8.1f ms  median %8.3f ms (min %.3f max %.3f)  %6.2f GFLOP/s\n", c.what,
                fp16 ? "f16s" : "f32", std::chrono::duration<double, std::milli>(t1 - t0).count(),
                std::chrono::duration<double, std::milli>(t2 - t1).count(), med, dt.front(), dt.back(), 2 * macs / (med * 1e6));
  }
  return 0;
}
