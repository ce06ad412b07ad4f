// NC4HW4 bindings reinterpreted as plain NCHW when the CPU runs the whole plan (ops.h relayout_plain).
#include "binding.h"

namespace vilrt::cpu {

std::optional<Plan> relayout_plain(const Plan& p, int* count) {
  int n = 0;
  for (const auto& b : p.bindings) n += b.layout == Layout::NC4HW4;
  *count = n;
  if (n == 0) return std::nullopt;
  Plan q;
  q.format_version = p.format_version;
  q.model_name = p.model_name;
  q.backend = p.backend;
  q.fp16 = p.fp16;
  q.inputs = p.inputs;
  q.outputs = p.outputs;
  q.bindings = p.bindings;
  q.kernels = p.kernels;
  q.memory = p.memory;
  q.weight_refs = p.weight_refs;
  for (size_t i = 0; i < q.bindings.size(); ++i) {
    Binding& b = q.bindings[i];
    if (b.layout != Layout::NC4HW4) continue;
    if (b.view_of >= 0) {
      const Binding& parent = p.bindings[size_t(b.view_of)];
      // only channel slices (same N, H, W) of a packed parent, at a channel offset that is a multiple of 4
      if (parent.layout != Layout::NC4HW4 || parent.shape.size() != 4 || b.shape.size() != 4 || b.shape[0] != parent.shape[0] ||
          b.shape[2] != parent.shape[2] || b.shape[3] != parent.shape[3] || b.strides != parent.strides)
        return std::nullopt;
      const uint64_t es = plan::dtype_size(b.dtype), plane = uint64_t(b.shape[2] * b.shape[3]) * es;
      if ((b.offset - parent.offset) % (4 * plane)) return std::nullopt;
      b.strides = plan::dense_strides(Layout::Plain, parent.shape);
    } else {
      if (!b.is_dense()) return std::nullopt;
      b.strides = plan::dense_strides(Layout::Plain, b.shape);
    }
    b.layout = Layout::Plain;
  }
  // A plain view of packed storage (a reshape of an NC4HW4 tensor) maps elements differently once the
  // parent is plain: refuse.
  for (size_t i = 0; i < p.bindings.size(); ++i) {
    const Binding& b = p.bindings[i];
    if (b.view_of >= 0 && b.layout == Layout::Plain && p.bindings[size_t(b.view_of)].layout == Layout::NC4HW4) return std::nullopt;
  }
  q.weights = p.weights;  // ops decode their weights at construction; the caller frees this afterwards
  return q;
}

}  // namespace vilrt::cpu
