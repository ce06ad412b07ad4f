// litevilnet_fixture.h — the LiteViLNet case several suites check backends on: the built-in model at
// 96x320 (seeded weights, seed 3), seeded inputs (uniform [-2, 2), seeds 11, 12, ...) and the
// reference executor's logits for them. Built once per process on first use; not thread-safe to
// first-call concurrently (gtest runs tests serially).
#pragma once

#include <map>
#include <string>

#include "vilrt/ir/graph.h"
#include "vilrt/tensor.h"

namespace vilrt::fixtures {

const ir::Graph& litevilnet_96x320();
const std::map<std::string, Tensor>& litevilnet_inputs();
const Tensor& litevilnet_reference_logits();

}  // namespace vilrt::fixtures
