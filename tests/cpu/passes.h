// The compile options of the CPU kernel tests: every graph pass off except dead-code removal (the
// passes whose names start with "dead-code" in compiler::default_pipeline()), so a one-node graph
// reaches the backend as that node. Throws (fails the test) when the pipeline has no such pass, so a
// renamed pass cannot silently turn the filter into "everything off". Also: seeded uniform tensors.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/compiler/passes.h"
#include "vilrt/tensor.h"

namespace vilrt::testing_cpu {

inline std::vector<std::string> passes_but_dead_code() {
  std::vector<std::string> off;
  bool kept = false;
  for (const auto& p : compiler::default_pipeline()) {
    if (std::string(p.name).rfind("dead-code", 0) == 0) kept = true;
    else off.push_back(p.name);
  }
  if (!kept) throw std::logic_error("compiler::default_pipeline() has no pass named dead-code*; update tests/cpu/passes.h");
  return off;
}

// A tensor of `s` filled uniformly in [lo, hi) from `seed`.
inline Tensor rnd(Shape s, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  Tensor t(std::move(s));
  fill_uniform(t, seed, lo, hi);
  return t;
}

}  // namespace vilrt::testing_cpu
