// Plan helpers (layouts, strides, weights); the semantic verifier is verify.cpp.
#include <cstring>

#include "vilrt/plan/half.h"
#include "vilrt/plan/plan.h"
#include "vilrt/error.h"

namespace vilrt::plan {

const char* to_string(DType d) { return d == DType::F16 ? "f16" : "f32"; }
const char* to_string(Layout l) { return l == Layout::NC4HW4 ? "nc4hw4" : "plain"; }
const char* to_string(Backend b) { return b == Backend::Vulkan ? "vulkan" : "cpu"; }
const char* to_string(Activation a) { return ir::is_valid_activation(unsigned(a)) ? ir::activation_name(a) : "?"; }
const char* activation_ir_name(Activation a) { return ir::activation_name(a); }

Activation activation_from_name(const std::string& n) {
  if (auto a = ir::activation_from_name(n)) return *a;
  fail(ErrorCategory::InvalidModel, "unknown activation '{}'", n);
}

size_t dtype_size(DType d) { return d == DType::F16 ? 2 : 4; }

std::vector<int64_t> dense_strides(Layout layout, const Shape& s) {
  if (layout == Layout::NC4HW4) {
    if (s.size() != 4) fail(ErrorCategory::Internal, "NC4HW4 needs rank 4, shape {}", shape_str(s));
    const int64_t c4 = (s[1] + 3) / 4;
    return {c4 * s[2] * s[3] * 4, s[2] * s[3] * 4, s[3] * 4, 4};
  }
  std::vector<int64_t> st(s.size(), 1);
  for (int64_t i = int64_t(s.size()) - 2; i >= 0; --i) st[size_t(i)] = st[size_t(i + 1)] * s[size_t(i + 1)];
  return st;
}

int64_t dense_elements(Layout layout, const Shape& s) {
  if (layout == Layout::NC4HW4) return s.at(0) * ((s.at(1) + 3) / 4) * 4 * s.at(2) * s.at(3);
  return numel(s);
}

int64_t Binding::position(const std::vector<int64_t>& idx) const {
  if (layout == Layout::NC4HW4)
    return idx[0] * strides[0] + (idx[1] / 4) * strides[1] + idx[2] * strides[2] + idx[3] * strides[3] + idx[1] % 4;
  int64_t p = 0;
  for (size_t i = 0; i < idx.size(); ++i) p += idx[i] * strides[i];
  return p;
}

uint64_t Binding::span_bytes() const {
  if (numel(shape) == 0) return 0;
  std::vector<int64_t> last(shape.size());
  for (size_t i = 0; i < shape.size(); ++i) last[i] = shape[i] - 1;
  int64_t p = position(last);
  if (layout == Layout::NC4HW4) p += 3 - (shape[1] - 1) % 4;  // padding lanes of the last block
  return uint64_t(p + 1) * dtype_size(dtype);
}

Tensor Plan::weight(uint32_t index) const {
  const WeightRef& r = weight_refs.at(index);
  Tensor t(r.shape);
  const uint8_t* src = weights.data() + r.offset;
  if (r.dtype == DType::F32) {
    std::memcpy(t.data.data(), src, t.data.size() * 4);
  } else {
    for (size_t i = 0; i < t.data.size(); ++i) {
      uint16_t h;
      std::memcpy(&h, src + 2 * i, 2);
      t.data[i] = half_to_float(h);
    }
  }
  return t;
}

ConvParams conv_params_from(const ir::Attrs& attrs, const Shape& w, const std::string& owner) {
  if (w.size() != 3 && w.size() != 4) fail(ErrorCategory::InvalidModel, "{}: conv weight has rank {}, expected 3 or 4", owner, w.size());
  const bool one_d = w.size() == 3;
  const size_t sp = one_d ? 1 : 2;
  const auto st = ir::attr_ints(attrs, "strides", std::vector<int64_t>(sp, 1), owner);
  const auto dl = ir::attr_ints(attrs, "dilations", std::vector<int64_t>(sp, 1), owner);
  const auto pd = ir::attr_ints(attrs, "pads", std::vector<int64_t>(2 * sp, 0), owner);
  if (st.size() != sp || dl.size() != sp || pd.size() != 2 * sp)
    fail(ErrorCategory::InvalidModel, "{}: strides / dilations / pads have {} / {} / {} values, expected {} / {} / {}", owner, st.size(), dl.size(),
         pd.size(), sp, sp, 2 * sp);
  ConvParams c;
  c.kernel_h = one_d ? 1 : int32_t(w[2]);
  c.kernel_w = int32_t(w.back());
  c.stride_h = one_d ? 1 : int32_t(st[0]);
  c.stride_w = int32_t(st.back());
  c.dilation_h = one_d ? 1 : int32_t(dl[0]);
  c.dilation_w = int32_t(dl.back());
  c.pad_top = one_d ? 0 : int32_t(pd[0]);
  c.pad_left = one_d ? int32_t(pd[0]) : int32_t(pd[1]);
  c.pad_bottom = one_d ? 0 : int32_t(pd[2]);
  c.pad_right = one_d ? int32_t(pd[1]) : int32_t(pd[3]);
  c.groups = int32_t(ir::attr_int(attrs, "group", 1, owner));
  return c;
}

}  // namespace vilrt::plan
