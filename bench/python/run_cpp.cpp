// bench_python_run_cpp PLAN [ITERATIONS] [THREADS] [--all] — the C++ side of the Python overhead bench: the
// median wall time of one ExecutionContext::run() with the inputs and outputs bound per call exactly
// as vilrt.Context.run() binds them (set_input / set_output of caller buffers, then run()); --all
// also prints every timed run ("times_ms v1 v2 ...", in run order).
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <random>
#include <string_view>
#include <vector>

#include "vilrt/error.h"
#include "vilrt/runtime/engine.h"

int main(int argc, char** argv) try {
  if (argc < 2) {
    fmt::print(stderr, "usage: {} PLAN [ITERATIONS=1000] [THREADS=1]\n", argv[0]);
    return 2;
  }
  const int iters = argc > 2 ? std::atoi(argv[2]) : 1000;
  vilrt::rt::EngineOptions o;
  o.backend = "cpu";
  o.threads = argc > 3 ? std::atoi(argv[3]) : 1;
  o.log_config = false;
  auto engine = vilrt::rt::Engine::load(argv[1], o);
  auto ctx = engine->create_context();
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<std::vector<float>> ins, outs;
  for (const auto& t : engine->inputs()) {
    ins.emplace_back(static_cast<size_t>(vilrt::numel(t.shape)));
    for (float& v : ins.back()) v = u(rng);
  }
  for (const auto& t : engine->outputs()) outs.emplace_back(static_cast<size_t>(vilrt::numel(t.shape)));
  auto once = [&] {
    for (size_t i = 0; i < ins.size(); ++i)
      ctx->set_input(engine->inputs()[i].name, vilrt::rt::ConstTensorView(ins[i].data(), engine->inputs()[i].shape));
    for (size_t i = 0; i < outs.size(); ++i)
      ctx->set_output(engine->outputs()[i].name, vilrt::rt::TensorView(outs[i].data(), engine->outputs()[i].shape));
    ctx->run();
  };
  for (int i = 0; i < std::min(iters, 20); ++i) once();
  std::vector<double> ms;
  ms.reserve(iters);
  for (int i = 0; i < iters; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    once();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  const std::vector<double> in_order = ms;
  std::sort(ms.begin(), ms.end());
  fmt::print("cpp median_ms {:.6f} iterations {}\n", ms[ms.size() / 2], iters);
  if (argc > 4 && std::string_view(argv[4]) == "--all") {
    fmt::print("times_ms");
    for (double v : in_order) fmt::print(" {:.6f}", v);
    fmt::print("\n");
  }
  return 0;
} catch (const vilrt::Error& e) {
  fmt::print(stderr, "bench_python_run_cpp: {}\n", e.what());
  return 1;
}
