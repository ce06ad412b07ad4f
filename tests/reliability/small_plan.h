// small_plan.h — the plan the reliability suites run: the built-in LiteViLNet at 64x96 (seeded
// weights, seed 3), FP32 or FP16 storage, compiled once per process; and seeded inputs for it.
// Not thread-safe on first call (call it before starting threads).
#pragma once

#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::reltest {

inline const plan::Plan& small_plan(bool fp16 = false) {
  static const auto build = [](bool h) {
    models::LiteViLNetOptions o;
    o.height = 64;
    o.width = 96;
    o.seed = 3;
    compiler::CompileOptions co;
    co.fp16 = h;
    return compiler::compile(models::build_litevilnet(o), co).plan;
  };
  static const plan::Plan p32 = build(false), p16 = build(true);
  return fp16 ? p16 : p32;
}

// Seeded uniform [-2, 2) inputs of the plan's input shapes (the same for every engine of it).
inline std::vector<Tensor> small_inputs(const rt::Engine& e) {
  std::vector<Tensor> v;
  uint64_t seed = 21;
  for (const auto& i : e.inputs()) {
    Tensor t(i.shape);
    fill_uniform(t, seed++, -2.f, 2.f);
    v.push_back(std::move(t));
  }
  return v;
}

// One run of a fresh context of `e` on small_inputs: the logits.
inline std::vector<float> run_once(const rt::Engine& e) {
  const auto in = small_inputs(e);
  auto ctx = e.create_context();
  for (size_t i = 0; i < in.size(); ++i) ctx->set_input(e.inputs()[i].name, rt::ConstTensorView(in[i]));
  ctx->run();
  const auto o = ctx->output("logits");
  return {o.begin(), o.end()};
}

}  // namespace vilrt::reltest
