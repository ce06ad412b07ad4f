// bench_kernels — single kernels on the Vulkan device (NodeRunner), each run N times after a warm-up:
// median device time (timestamps) and wall time, GFLOP/s. Only timing; correctness is in tests.
//   bench_kernels [--runs 10] [--fp16] [--plain] [--no-texel]
// NC4HW4 tensors by default (the texel conv families); --plain uses dense NCHW (storage-buffer shaders),
// --no-texel turns the texel families off (DeviceOptions::texel_buffers).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "vilrt/vulkan/node_runner.h"

using namespace vilrt;

namespace {
ir::Node conv(int64_t g, int64_t k, int64_t s, const std::string& act = "relu") {
  ir::Node n;
  n.name = "conv";
  n.op = ir::OpType::FusedConv;
  n.attrs["group"] = g;
  n.attrs["kernel_shape"] = std::vector<int64_t>{k, k};
  n.attrs["strides"] = std::vector<int64_t>{s, s};
  n.attrs["pads"] = std::vector<int64_t>{k / 2, k / 2, k / 2, k / 2};
  n.attrs["dilations"] = std::vector<int64_t>{1, 1};
  n.attrs["activation"] = act;
  return n;
}
Tensor rnd(const Shape& s, uint64_t seed) {
  Tensor t(s);
  fill_uniform(t, seed, -1.f, 1.f);
  return t;
}
}  // namespace

int main(int argc, char** argv) {
  int runs = 10;
  shaders::Precision p = shaders::Precision::F32;
  plan::Layout layout = plan::Layout::NC4HW4;
  vk::DeviceOptions dopt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) runs = std::stoi(argv[++i]);
    else if (a == "--fp16") p = shaders::Precision::F16Storage;
    else if (a == "--plain") layout = plan::Layout::Plain;
    else if (a == "--no-texel") dopt.texel_buffers = false;
    else { std::fprintf(stderr, "unknown argument %s\n", a.c_str()); return 2; }
  }
  auto dev = vk::Device::create(dopt);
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
    ir::Node n = conv(c.g, c.k, c.s, "relu");
    Tensor x = rnd({1, c.cin, c.h, c.w}, 1), w = rnd({c.cout, c.cin / c.g, c.k, c.k}, 2), b = rnd({c.cout}, 3);
    const auto t0 = std::chrono::steady_clock::now();
    vk::NodeRunner r(dev, n, {&x, &w, &b}, p, true, layout);
    const auto t1 = std::chrono::steady_clock::now();
    r.run();  // first run (lazy JIT on some drivers)
    const auto t2 = std::chrono::steady_clock::now();
    std::vector<double> dt;
    for (int i = 0; i < runs; ++i) {
      r.run();
      dt.push_back(r.program().total_ms());
    }
    std::sort(dt.begin(), dt.end());
    const int64_t oh = (c.h + 2 * (c.k / 2) - c.k) / c.s + 1, ow = (c.w + 2 * (c.k / 2) - c.k) / c.s + 1;
    const double macs = double(c.cout) * (c.cin / c.g) * c.k * c.k * oh * ow;
    const double med = dt[dt.size() / 2];
    std::printf("%-24s %-5s prepare %7.1f ms first %8.1f ms  median %8.3f ms (min %.3f max %.3f)  %6.2f GFLOP/s\n", c.what,
                shaders::to_string(p), std::chrono::duration<double, std::milli>(t1 - t0).count(),
                std::chrono::duration<double, std::milli>(t2 - t1).count(), med, dt.front(), dt.back(), 2 * macs / (med * 1e6));
  }
  return 0;
}
