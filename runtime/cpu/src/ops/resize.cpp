// Resize (linear / nearest over H and W): per-coordinate source tables built at load.
#include "factories.h"

#include <algorithm>
#include <cmath>

namespace vilrt::cpu {
namespace {

// ONNX Resize coordinate transform (as the reference kernel).
double source_coord(const std::string& mode, int64_t i, int64_t in_len, int64_t out_len, double scale) {
  if (mode == "align_corners") return out_len == 1 ? 0.0 : double(i) * double(in_len - 1) / double(out_len - 1);
  if (mode == "asymmetric") return double(i) / scale;
  if (mode == "pytorch_half_pixel" && out_len == 1) return 0.0;
  return (double(i) + 0.5) / scale - 0.5;
}

// Whether a linear x table is the half-pixel x2 pattern that the kernel's vector pass computes: out[2i] blends
// (i-1, i) by 0.75 and out[2i+1] blends (i, i+1) by 0.25, the ends clamped onto one source pixel.
bool is_up2x(int64_t w, int64_t ow, const std::vector<int32_t>& x0, const std::vector<int32_t>& x1, const std::vector<float>& wx) {
  if (w < 1 || ow != 2 * w) return false;
  for (int64_t i = 0; i < w; ++i) {
    const int64_t e = 2 * i, o = e + 1;
    const bool even = i == 0 ? x0[e] == 0 && (wx[e] == 0.f || x1[e] == 0) : x0[e] == i - 1 && x1[e] == i && wx[e] == 0.75f;
    const bool odd = i == w - 1 ? x0[o] == i && (wx[o] == 0.f || x1[o] == i) : x0[o] == i && x1[o] == i + 1 && wx[o] == 0.25f;
    if (!even || !odd) return false;
  }
  return true;
}

class ResizeOp final : public Op {
 public:
  PlaneRef x, y;
  bool nearest = false, up2x = false;
  std::vector<int32_t> y0, y1, x0, x1;
  std::vector<float> wy, wx;
  const KernelTable* t = nullptr;
  void run(const RunEnv& e) const override {
    ResizeTables tb{y0.data(), y1.data(), x0.data(), x1.data(), wy.data(), wx.data(), up2x};
    t->resize(x.at(e), y.at(e), x.n, x.c, x.h, x.w, y.h, y.w, tb, nearest, e.ex);
  }
  int64_t scratch_floats(int) const override { return resize_scratch_floats(x.w, y.w); }
  const char* impl() const override { return up2x ? "resize_x2" : "resize"; }
};

}  // namespace

std::unique_ptr<Op> make_resize(const Plan& p, const Kernel& kn, const KernelTable& t) {
  const ir::Node n = node_of(kn);
  auto op = std::make_unique<ResizeOp>();
  op->t = &t;
  op->x = operand_planes(p, kn, 0);
  op->y = planes_of(p, kn.outputs.at(0));
  if (p.bindings[kn.operands[0].index].shape.size() != 4) no_fast("resize rank");
  if (op->x.n != op->y.n || op->x.c != op->y.c) no_fast("resize over N or C");
  const std::string mode = n.attr_string("mode", "linear"), ct = n.attr_string("coordinate_transformation_mode", "half_pixel");
  const std::string nm = n.attr_string("nearest_mode", "round_prefer_floor");
  if (mode != "linear" && mode != "nearest") no_fast("resize mode " + mode);
  op->nearest = mode == "nearest";
  const auto sc = n.attr_floats("scales");
  const double sh = sc.size() == 4 ? sc[2] : double(op->y.h) / double(op->x.h), sw = sc.size() == 4 ? sc[3] : double(op->y.w) / double(op->x.w);
  auto table = [&](int64_t in_len, int64_t out_len, double s, std::vector<int32_t>& i0, std::vector<int32_t>& i1, std::vector<float>& wt) {
    for (int64_t o = 0; o < out_len; ++o) {
      const double f = source_coord(ct, o, in_len, out_len, s);
      if (op->nearest) {
        int64_t i;
        if (nm == "floor") i = int64_t(std::floor(f));
        else if (nm == "ceil") i = int64_t(std::ceil(f));
        else if (nm == "round_prefer_ceil") i = int64_t(std::floor(f + 0.5));
        else i = int64_t(std::ceil(f - 0.5));
        i = std::clamp<int64_t>(i, 0, in_len - 1);
        i0.push_back(int32_t(i));
        i1.push_back(int32_t(i));
        wt.push_back(0.f);
        continue;
      }
      const double c = std::clamp(f, 0.0, double(in_len - 1));
      const int64_t a = int64_t(std::floor(c)), b = std::min(a + 1, in_len - 1);
      i0.push_back(int32_t(a));
      i1.push_back(int32_t(b));
      wt.push_back(float(c - double(a)));
    }
  };
  table(op->x.h, op->y.h, sh, op->y0, op->y1, op->wy);
  table(op->x.w, op->y.w, sw, op->x0, op->x1, op->wx);
  op->up2x = !op->nearest && is_up2x(op->x.w, op->y.w, op->x0, op->x1, op->wx);
  return op;
}

}  // namespace vilrt::cpu
