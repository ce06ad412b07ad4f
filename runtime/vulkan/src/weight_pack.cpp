// Weight rearrangement for the texel conv families (conv4.comp, dw4.comp); see kernels.h WeightPack.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/vulkan/kernels.h"

namespace vilrt::vk {

namespace {
struct Dims { int64_t oc, c, kh, kw; };
Dims conv_dims(const Shape& s) {
  if (s.size() != 4) fail(ErrorCategory::Internal, "texel weight packing needs a 4-D conv weight, not {}", shape_str(s));
  return {s[0], s[1], s[2], s[3]};
}
int64_t quads(int64_t n) { return (n + 3) / 4; }
}  // namespace

int64_t packed_weight_elements(WeightPack pack, const Shape& shape) {
  switch (pack) {
    case WeightPack::Dense: return numel(shape);
    case WeightPack::ConvTexel: {
      const Dims d = conv_dims(shape);
      return quads(d.oc) * quads(d.c) * d.kh * d.kw * 16;
    }
    case WeightPack::DwTexel: {
      const Dims d = conv_dims(shape);
      return quads(d.oc) * d.kh * d.kw * 4;
    }
  }
  fail(ErrorCategory::Internal, "unknown weight packing {}", int(pack));
}

std::vector<float> pack_weight(WeightPack pack, const Shape& shape, const std::vector<float>& w) {
  if (pack == WeightPack::Dense) return w;
  const Dims d = conv_dims(shape);
  if (int64_t(w.size()) != numel(shape)) fail(ErrorCategory::Internal, "weight of {} elements for shape {}", w.size(), shape_str(shape));
  std::vector<float> out(size_t(packed_weight_elements(pack, shape)), 0.f);
  auto at = [&](int64_t o, int64_t c, int64_t h, int64_t x) { return w[size_t(((o * d.c + c) * d.kh + h) * d.kw + x)]; };
  if (pack == WeightPack::ConvTexel) {
    const int64_t C4 = quads(d.c);
    for (int64_t o = 0; o < d.oc; ++o)
      for (int64_t c = 0; c < d.c; ++c)
        for (int64_t h = 0; h < d.kh; ++h)
          for (int64_t x = 0; x < d.kw; ++x) {
            const int64_t texel = (((o / 4) * C4 + c / 4) * d.kh + h) * d.kw * 4 + x * 4 + c % 4;
            out[size_t(texel * 4 + o % 4)] = at(o, c, h, x);
          }
    return out;
  }
  if (d.c != 1) fail(ErrorCategory::Internal, "depthwise texel packing of a weight with {} input channels", d.c);
  for (int64_t o = 0; o < d.oc; ++o)
    for (int64_t h = 0; h < d.kh; ++h)
      for (int64_t x = 0; x < d.kw; ++x) out[size_t((((o / 4) * d.kh + h) * d.kw + x) * 4 + o % 4)] = at(o, 0, h, x);
  return out;
}

}  // namespace vilrt::vk
