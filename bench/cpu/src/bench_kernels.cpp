// Google Benchmark microbenchmarks of the CPU kernels on LiteViLNet's shapes, one thread by default
// (VILRT_BENCH_THREADS via --benchmark args is not used: threads are the benchmark's Arg 1).
// Reports CPU time (less noisy than wall on a shared machine) and GMAC/s as a counter.
#include <benchmark/benchmark.h>

#include <cstring>
#include <new>

#include "single_op.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/runtime/host_memory.h"

namespace vilrt::bench {
namespace {

Tensor rnd(Shape s, uint64_t seed) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, -1.f, 1.f);
  return t;
}

struct ConvCase { int64_t cin, cout, h, w, k, stride, groups; const char* act; };

ir::Graph conv_graph(const ConvCase& c) {
  ir::Graph g;
  g.add_input("x", {1, c.cin, c.h, c.w});
  g.add_weight("w", rnd({c.cout, c.cin / c.groups, c.k, c.k}, 1));
  g.add_weight("b", rnd({c.cout}, 2));
  ir::Attrs a{{"strides", std::vector<int64_t>{c.stride, c.stride}},
              {"pads", std::vector<int64_t>{c.k / 2, c.k / 2, c.k / 2, c.k / 2}},
              {"group", c.groups},
              {"activation", std::string(c.act)}};
  g.add_output(g.add_node(ir::OpType::FusedConv, "conv", {"x", "w", "b"}, a));
  ir::verify(g);
  return g;
}

void run_plan(benchmark::State& st, plan::Plan p, int threads, double macs, bool fuse = true, bool winograd = true, bool bf16 = false) {
  rt::EngineOptions eo;
  eo.cpu.fuse = fuse;
  eo.cpu.winograd = winograd;
  eo.cpu.bf16 = bf16;
  eo.backend = "cpu";
  eo.threads = threads;
  eo.log_config = false;
  auto e = rt::Engine::create(std::move(p), eo);
  auto ctx = e->create_context();
  // Inputs in host_alloc memory (huge pages where granted), as the network's intermediate tensors
  // are in the context's arena: a kernel's time here is its time inside a plan.
  std::vector<rt::HostBlock> ins;
  for (const auto& i : e->inputs()) {
    const Tensor t = rnd(i.shape, 9);
    ins.emplace_back(rt::host_alloc(size_t(t.size()) * sizeof(float), true));
    if (!ins.back()) throw std::bad_alloc();
    std::memcpy(ins.back().get(), t.ptr(), size_t(t.size()) * sizeof(float));
    ctx->set_input(i.name, rt::ConstTensorView(static_cast<const float*>(ins.back().get()), i.shape));
  }
  for (auto _ : st) ctx->run();
  st.counters["GMAC/s"] = benchmark::Counter(macs / 1e9, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Conv(benchmark::State& st, ConvCase c, bool fp16) {
  auto g = conv_graph(c);
  const int64_t oh = (c.h + c.stride - 1) / c.stride, ow = (c.w + c.stride - 1) / c.stride;
  const double macs = double(c.cout) * double(c.cin / c.groups) * double(c.k * c.k) * double(oh * ow);
  run_plan(st, compile_one(g, fp16), int(st.range(0)), macs);
}

#define CONV(name, ...) \
  BENCHMARK_CAPTURE(BM_Conv, name, ConvCase{__VA_ARGS__}, false)->Arg(1)->Arg(2)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
// pointwise
CONV(pw_16to64_192x624, 16, 64, 192, 624, 1, 1, 1, "relu")
// graph input and output, so dense: 192x624 planes lie 117 x 4 KiB apart (every channel stream in the same L1 sets),
// 192x620 planes do not (what the compiler's pad_planes gives the network's inner tensors)
CONV(pw_16to16_192x624, 16, 16, 192, 624, 1, 1, 1, "none")
CONV(pw_16to16_192x620, 16, 16, 192, 620, 1, 1, 1, "none")
CONV(pw_72to24_96x312, 72, 24, 96, 312, 1, 1, 1, "none")
CONV(pw_960to128_12x39, 960, 128, 12, 39, 1, 1, 1, "gelu")
CONV(pw_960to480_12x39, 960, 480, 12, 39, 1, 1, 1, "none")
CONV(pw_480to480_3x10, 480, 480, 3, 10, 1, 1, 1, "none")  // 96x320 input: the deepest maps
// dense 3x3
CONV(c3_3to16_s2_384x1248, 3, 16, 384, 1248, 3, 2, 1, "hardswish")
CONV(c3_16to16_192x624, 16, 16, 192, 624, 3, 1, 1, "relu")
CONV(c3_32to16_192x624, 32, 16, 192, 624, 3, 1, 1, "relu")
CONV(c3_192to64_24x78, 192, 64, 24, 78, 3, 1, 1, "relu")  // Winograd, 3 tile blocks: the decoder's first conv
CONV(c3_480to480_12x39, 480, 480, 12, 39, 3, 1, 1, "relu")
CONV(c3_480to960_12x39, 480, 960, 12, 39, 3, 1, 1, "relu")
CONV(c3_480to480_3x10, 480, 480, 3, 10, 3, 1, 1, "relu")
// depthwise
CONV(dw3_16_192x624, 16, 16, 192, 624, 3, 1, 16, "relu")
CONV(dw3_64_s2_192x624, 64, 64, 192, 624, 3, 2, 64, "relu")
CONV(dw5_72_s2_96x312, 72, 72, 96, 312, 5, 2, 72, "relu")
CONV(dw5_120_48x156, 120, 120, 48, 156, 5, 1, 120, "relu")
CONV(dw7_128_12x39, 128, 128, 12, 39, 7, 1, 128, "gelu")
CONV(dw5_960_12x39, 960, 960, 12, 39, 5, 1, 960, "hardswish")  // the deepest blocks: small planes, borders on most vectors
CONV(dw3_184_24x78, 184, 184, 24, 78, 3, 1, 184, "hardswish")
CONV(dw3_16_s2_32x312, 16, 16, 32, 312, 3, 2, 16, "relu")  // L2-resident: the kernel without memory traffic
CONV(dw3_16_32x312, 16, 16, 32, 312, 3, 1, 16, "relu")

// Winograd F(4x4, 3x3) against the GEMM conv on the same stride-1 3x3 conv (Arg 0: GEMM, 1: Winograd),
// 1 thread: the crossover behind kWinogradMinChannels (runtime/cpu kernels.h). GMAC/s counts the
// direct conv's MACs for both, so it compares times.
void BM_Wino(benchmark::State& st, ConvCase c) {
  auto g = conv_graph(c);
  const double macs = double(c.cout) * double(c.cin) * 9.0 * double(c.h * c.w);
  run_plan(st, compile_one(g, false), 1, macs, true, st.range(0) != 0);
}
#define WINO(name, ...) \
  BENCHMARK_CAPTURE(BM_Wino, name, ConvCase{__VA_ARGS__})->Arg(0)->Arg(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
WINO(c3_8to8_192x624, 8, 8, 192, 624, 3, 1, 1, "relu")     // msfm.0 rgb_conv / geo_conv (GEMM below 16 channels)
WINO(c3_8to16_192x624, 8, 16, 192, 624, 3, 1, 1, "relu")    // msfm.0 fuse
WINO(c3_12to12_96x312, 12, 12, 96, 312, 3, 1, 1, "relu")   // msfm.1 rgb_conv / geo_conv
WINO(c3_12to24_96x312, 12, 24, 96, 312, 3, 1, 1, "relu")   // msfm.1 fuse
WINO(c3_16to16_96x312, 16, 16, 96, 312, 3, 1, 1, "relu")
WINO(c3_16to16_192x624, 16, 16, 192, 624, 3, 1, 1, "relu")  // geo.stem.3, decoder.up.3.conv.3
WINO(c3_32to16_96x312, 32, 16, 96, 312, 3, 1, 1, "relu")
WINO(c3_32to16_192x624, 32, 16, 192, 624, 3, 1, 1, "relu")  // decoder.up.3.conv.0
WINO(c3_48to16_96x312, 48, 16, 96, 312, 3, 1, 1, "relu")    // decoder.up.2.conv.0
WINO(c3_24to24_96x312, 24, 24, 96, 312, 3, 1, 1, "relu")
WINO(c3_32to32_96x312, 32, 32, 96, 312, 3, 1, 1, "relu")
WINO(c3_48to48_48x156, 48, 48, 48, 156, 3, 1, 1, "relu")
WINO(c3_64to64_48x156, 64, 64, 48, 156, 3, 1, 1, "relu")
WINO(c3_128to128_24x78, 128, 128, 24, 78, 3, 1, 1, "relu")
WINO(c3_480to480_12x39, 480, 480, 12, 39, 3, 1, 1, "relu")

// The GEMM conv with FP32 against BF16 dot products (Arg 0: FP32, 1: BF16 where the CPU has
// avx512_bf16, else FP32 again), FP16 storage, Winograd off, 1 thread: what the BF16 kernel gains per
// layer. GMAC/s counts the conv's MACs.
void BM_Bf16(benchmark::State& st, ConvCase c) {
  auto g = conv_graph(c);
  const int64_t oh = (c.h + c.stride - 1) / c.stride, ow = (c.w + c.stride - 1) / c.stride;
  const double macs = double(c.cout) * double(c.cin / c.groups) * double(c.k * c.k) * double(oh * ow);
  run_plan(st, compile_one(g, true), 1, macs, true, false, st.range(0) != 0);
}
#define BF16(name, ...) \
  BENCHMARK_CAPTURE(BM_Bf16, name, ConvCase{__VA_ARGS__})->Arg(0)->Arg(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BF16(pw_960to480_12x39, 960, 480, 12, 39, 1, 1, 1, "none")  // msfm.4 reduce
BF16(pw_112to672_24x78, 112, 672, 24, 78, 1, 1, 1, "hardswish")  // stage3 expand
BF16(pw_672to112_24x78, 672, 112, 24, 78, 1, 1, 1, "none")  // stage3 project
BF16(pw_16to64_192x624, 16, 64, 192, 624, 1, 1, 1, "relu")
BF16(c3_480to480_12x39, 480, 480, 12, 39, 3, 1, 1, "relu")
BF16(c3_16to32_96x312, 16, 32, 96, 312, 3, 1, 1, "relu")  // the row path

// Bilinear x2 (half-pixel) resizes of the decoder and the logits at 384x1248; MACs counted as 2 per output.
void BM_Resize(benchmark::State& st, int64_t c, int64_t h, int64_t w) {
  ir::Graph g;
  g.add_input("x", {1, c, h, w});
  g.add_output(g.add_node(ir::OpType::Resize, "up", {"x"},
                          {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string("half_pixel")},
                           {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}}));
  ir::verify(g);
  run_plan(st, compile_one(g), int(st.range(0)), 2.0 * double(c * 4 * h * w));
}
BENCHMARK_CAPTURE(BM_Resize, up_128_12x39, 128, 12, 39)->Arg(1)->Arg(2)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, up_16_96x312, 16, 96, 312)->Arg(1)->Arg(2)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Resize, up_2_192x624, 2, 192, 624)->Arg(1)->Arg(2)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);

// MobileNetV3 expand (1x1, relu) -> depthwise 3x3 pair, fused by the backend or not (Arg 1).
void BM_PwDw(benchmark::State& st, int64_t cin, int64_t cexp, int64_t h, int64_t w, int64_t k, int64_t s) {
  ir::Graph g;
  g.add_input("x", {1, cin, h, w});
  g.add_weight("w1", rnd({cexp, cin, 1, 1}, 1));
  g.add_weight("b1", rnd({cexp}, 2));
  g.add_weight("w2", rnd({cexp, 1, k, k}, 3));
  g.add_weight("b2", rnd({cexp}, 4));
  const auto e = g.add_node(ir::OpType::FusedConv, "pw", {"x", "w1", "b1"}, {{"activation", std::string("relu")}});
  g.add_output(g.add_node(ir::OpType::FusedConv, "dw", {e, "w2", "b2"},
                          {{"strides", std::vector<int64_t>{s, s}}, {"pads", std::vector<int64_t>{k / 2, k / 2, k / 2, k / 2}},
                           {"group", cexp}, {"activation", std::string("relu")}}));
  ir::verify(g);
  const double macs = double(cin * cexp * h * w) + double(cexp * k * k * (h / s) * (w / s));
  run_plan(st, compile_one(g), 1, macs, st.range(0) != 0);
}
BENCHMARK_CAPTURE(BM_PwDw, stage1_16to64_s2_192x624, 16, 64, 192, 624, 3, 2)->Arg(0)->Arg(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PwDw, stage1_24to72_s1_96x312, 24, 72, 96, 312, 3, 1)->Arg(0)->Arg(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PwDw, stage3_112to672_s1_24x78, 112, 672, 24, 78, 3, 1)->Arg(0)->Arg(1)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vilrt::bench

BENCHMARK_MAIN();
