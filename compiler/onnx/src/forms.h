// Exporter forms rewritten at the ONNX level before the import (internal to vilrt_onnx): the
// computations other authors and exporters write with ops vilrt imports only on constants (Exp,
// Less, Where) or not at all (ReduceMax, ReduceSum), each replaced by the op that means the same:
//   lerp-where   Where(Less(w, 0.5), s + w(e - s), e - (e - s)(1 - w))   (torch.onnx's torch.lerp)
//                -> s + w(e - s)   (the two branches are the same function of s, e, w)
//   softmax      Exp(x - ReduceMax(x, a)) / ReduceSum(Exp(..), a), keepdims, one axis a (also
//                without the max) -> Softmax(x, axis a); at opsets < 13 only for a = -1
//   sigmoid      Reciprocal(1 + Exp(-x)) or Div(1, 1 + Exp(-x)) -> Sigmoid(x)
//   relu-clip    Clip(Relu(x), lo >= 0, hi) -> Clip(x, lo, hi)
//   hardswish    x * Clip(x + 3, 0, 6) / 6 (a chain of Mul / Div by scalars, any association)
//                -> x * HardSigmoid(x; alpha 1/6, beta 1/2)
//   times-one    Mul(x, 1), Div(x, 1) with a rank-0 constant 1 -> Identity(x)
// A node a rewrite leaves unread is dropped (those nodes only: every other node is imported, and
// refused, as before). Forms that do not match exactly are left alone, so an unsupported op keeps
// its importer's error naming the node. Pure function of the graph; thread-safe.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <onnx/onnx_pb.h>

namespace vilrt::onnx::detail {

// The graph's nodes with the forms above rewritten (topological order kept). counts: rule name ->
// number of rewrites (only rules that matched). ext_dir: external data of Constant nodes.
std::vector<::onnx::NodeProto> rewrite_exporter_forms(const ::onnx::GraphProto& g, int opset,
                                                      const std::filesystem::path& ext_dir,
                                                      std::map<std::string, int>& counts);

}  // namespace vilrt::onnx::detail
