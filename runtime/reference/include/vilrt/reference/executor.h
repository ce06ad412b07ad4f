// vilrt/reference/executor.h — runs an ir::Graph node by node with the reference kernels.
//
// Ownership: holds a reference to the graph, which must outlive the executor and stay unmodified.
// Thread-safety: run() is const and keeps no state; concurrent runs are safe.
// Failure: a missing/extra input or a wrong shape throws vilrt::Error(InvalidArgument) naming the
// input with expected and actual shapes; kernel errors name the node.
#pragma once

#include <map>
#include <string>

#include "vilrt/ir/graph.h"
#include "vilrt/tensor.h"

namespace vilrt::ref {

struct ExecOptions {
  bool run_training_only = false;   // also compute training-only nodes and training outputs
  bool keep_intermediates = false;  // return every tensor computed, not only the outputs
};

class Executor {
 public:
  // g must be verified (ir::verify) so that nodes are ordered and shapes known.
  explicit Executor(const ir::Graph& g, ExecOptions opts = {});
  std::map<std::string, Tensor> run(const std::map<std::string, Tensor>& inputs) const;

 private:
  const ir::Graph& g_;
  ExecOptions opts_;
};

}  // namespace vilrt::ref
