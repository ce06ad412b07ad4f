// Helpers shared by the ONNX frontend tests: raw tensor files and error statistics.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "vilrt/tensor.h"

namespace vilrt::onnx_test {

struct Diff {
  double max_abs = 0, mean_abs = 0, max_ref = 0;
};

inline Diff diff(const Tensor& got, const Tensor& want) {
  Diff d;
  if (got.data.size() != want.data.size() || got.data.empty()) {
    d.max_abs = INFINITY;
    return d;
  }
  double sum = 0;
  for (size_t i = 0; i < got.data.size(); ++i) {
    const double e = std::fabs(double(got.data[i]) - double(want.data[i]));
    if (!(e <= d.max_abs)) d.max_abs = std::isnan(e) ? INFINITY : std::max(d.max_abs, e);
    sum += std::isnan(e) ? INFINITY : e;
    d.max_ref = std::max(d.max_ref, std::fabs(double(want.data[i])));
  }
  d.mean_abs = sum / double(got.data.size());
  return d;
}

}  // namespace vilrt::onnx_test
