// One-op graphs compiled to single-kernel plans (bench and test helper): the real compiler path
// with every graph pass disabled, so the plan holds exactly the op under test.
#pragma once

#include <string>
#include <vector>

#include "vilrt/compiler/compile.h"
#include "vilrt/ir/graph.h"

namespace vilrt::bench {

struct OneOp {
  ir::Graph g;
  std::string out;
};

inline plan::Plan compile_one(const ir::Graph& g, bool fp16 = false, compiler::LayoutPolicy layout = compiler::LayoutPolicy::Plain) {
  compiler::CompileOptions o;
  o.fp16 = fp16;
  o.layout = layout;
  o.concat_elimination = false;
  for (const auto& p : compiler::default_pipeline())
    if (std::string(p.name) != "dead-code") o.disable_passes.push_back(p.name);
  return compiler::compile(g, o).plan;
}

}  // namespace vilrt::bench
