// vilrt/plan_exec/plan_executor.h — runs a compiled plan with the reference kernels.
//
// Every kernel reads its operands from the arena through its bindings (offset, strides, layout,
// dtype), widens FP16 to FP32, runs the reference kernel of its kind (FP32 math, double sums), and
// stores its output through the output binding (rounding to FP16 where the binding says so, padding
// lanes of NC4HW4 blocks written as zero). So it checks the whole plan — kernel list, views, concat
// slices, layouts, precision, memory plan — against the reference executor on the source graph.
//
// Ownership: holds a reference to the plan, which must outlive the executor; decoded weights are
// owned. Thread-safety: run() is const and allocates its own arena; concurrent runs are safe.
// Failure: vilrt::Error(InvalidArgument) naming an input that is missing, unknown or mis-shaped;
// kernel failures are rethrown naming the kernel index, name and kind.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/tensor.h"

namespace vilrt::plan_exec {

class PlanExecutor {
 public:
  explicit PlanExecutor(const plan::Plan& p);
  // inputs by name (the plan's input names, FP32 NCHW); returns every plan output by name.
  std::map<std::string, Tensor> run(const std::map<std::string, Tensor>& inputs) const;

 private:
  const plan::Plan& p_;
  std::vector<Tensor> weights_;  // decoded to FP32, by weight-ref index
};

// One-shot helper: PlanExecutor(p).run(inputs).
std::map<std::string, Tensor> run_plan(const plan::Plan& p, const std::map<std::string, Tensor>& inputs);

// Reads a binding out of an arena as a dense FP32 tensor / writes one into it (exposed for tests
// and for backends that want a reference gather/scatter).
Tensor read_binding(const plan::Binding& b, const uint8_t* arena);
void write_binding(const plan::Binding& b, const Tensor& t, uint8_t* arena);

}  // namespace vilrt::plan_exec
