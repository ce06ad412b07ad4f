// LiteViLNet in the IR. Structure and names follow models/python/litevilnet.py one to one.
#include "vilrt/models/litevilnet.h"

#include <cmath>

#include "builder.h"
#include "vilrt/error.h"

namespace vilrt::models {
namespace {

using ir::OpType;
using S = std::string;

constexpr int64_t kWidths[5] = {16, 24, 40, 112, 960};
constexpr int64_t kDecoder[5] = {128, 64, 32, 16, 16};

// torchvision's _make_divisible(v, 8).
int64_t make_divisible(double v, int64_t div = 8) {
  int64_t nv = std::max<int64_t>(div, int64_t(v + div / 2.0) / div * div);
  if (double(nv) < 0.9 * v) nv += div;
  return nv;
}

// ---------------------------------------------------------------- RGB stream (MobileNetV3-Large)

struct Bneck { int64_t cin, k, exp, cout; bool se; bool hs; int64_t stride; };
// torchvision mobilenet_v3_large inverted-residual settings: features[1..15].
constexpr Bneck kBnecks[15] = {
    {16, 3, 16, 16, false, false, 1},   {16, 3, 64, 24, false, false, 2},   {24, 3, 72, 24, false, false, 1},
    {24, 5, 72, 40, true, false, 2},    {40, 5, 120, 40, true, false, 1},   {40, 5, 120, 40, true, false, 1},
    {40, 3, 240, 80, false, true, 2},   {80, 3, 200, 80, false, true, 1},   {80, 3, 184, 80, false, true, 1},
    {80, 3, 184, 80, false, true, 1},   {80, 3, 480, 112, true, true, 1},   {112, 3, 672, 112, true, true, 1},
    {112, 5, 672, 160, true, true, 2},  {160, 5, 960, 160, true, true, 1},  {160, 5, 960, 160, true, true, 1},
};
constexpr float kMbnEps = 1e-3f;  // torchvision MobileNetV3 uses BatchNorm2d(eps=0.001)

S conv_bn_act(NetBuilder& b, const S& m, const S& x, int64_t cin, int64_t cout, int64_t k, int64_t stride,
              int64_t groups, OpType act, bool has_act, float eps) {
  S y = b.conv(m + ".0", x, cin, cout, k, stride, groups, false);
  y = b.bn(m + ".1", y, cout, eps);
  if (has_act) y = b.op(act, m + ".2", {y});
  return y;
}

S squeeze_excite(NetBuilder& b, const S& m, const S& x, int64_t c) {
  const int64_t sq = make_divisible(double(c) / 4.0);
  S s = b.op(OpType::GlobalAveragePool, m + ".avgpool", {x});
  s = b.conv(m + ".fc1", s, c, sq, 1, 1, 1, true);
  s = b.op(OpType::Relu, m + ".activation", {s});
  s = b.conv(m + ".fc2", s, sq, c, 1, 1, 1, true);
  s = b.op(OpType::HardSigmoid, m + ".scale_activation", {s}, {{"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  return b.op(OpType::Mul, m + ".scale", {s, x});
}

S inverted_residual(NetBuilder& b, const S& m, const S& x, const Bneck& c) {
  const OpType act = c.hs ? OpType::HardSwish : OpType::Relu;
  int j = 0;
  S y = x;
  if (c.exp != c.cin) y = conv_bn_act(b, m + ".block." + std::to_string(j++), y, c.cin, c.exp, 1, 1, 1, act, true, kMbnEps);
  y = conv_bn_act(b, m + ".block." + std::to_string(j++), y, c.exp, c.exp, c.k, c.stride, c.exp, act, true, kMbnEps);
  if (c.se) y = squeeze_excite(b, m + ".block." + std::to_string(j++), y, c.exp);
  y = conv_bn_act(b, m + ".block." + std::to_string(j++), y, c.exp, c.cout, 1, 1, 1, act, false, kMbnEps);
  if (c.stride == 1 && c.cin == c.cout) y = b.op(OpType::Add, m + ".residual", {x, y});
  return y;
}

std::vector<S> rgb_stream(NetBuilder& b, const S& x) {
  // features split [0:2][2:4][4:7][7:13][13:17]; children keep their features index.
  constexpr int kStageEnd[5] = {2, 4, 7, 13, 17};
  std::vector<S> taps;
  S y = x;
  int stage = 0;
  for (int i = 0; i < 17; ++i) {
    while (i >= kStageEnd[stage]) ++stage;
    const S m = "rgb.stage" + std::to_string(stage) + "." + std::to_string(i);
    if (i == 0) y = conv_bn_act(b, m, y, 3, 16, 3, 2, 1, OpType::HardSwish, true, kMbnEps);
    else if (i == 16) y = conv_bn_act(b, m, y, 160, 960, 1, 1, 1, OpType::HardSwish, true, kMbnEps);
    else y = inverted_residual(b, m, y, kBnecks[i - 1]);
    if (i + 1 == kStageEnd[stage]) taps.push_back(y);
  }
  return taps;
}

// ---------------------------------------------------------------- geometry stream

std::vector<S> geo_stream(NetBuilder& b, const S& x) {
  std::vector<S> taps;
  S y = b.conv("geo.stem.0", x, 3, 16, 3, 2);
  y = b.op(OpType::Relu, "geo.stem.2", {b.bn("geo.stem.1", y, 16)});
  y = b.conv("geo.stem.3", y, 16, 16, 3, 1);
  y = b.op(OpType::Relu, "geo.stem.5", {b.bn("geo.stem.4", y, 16)});
  taps.push_back(y);
  for (int s = 1; s < 5; ++s) {
    const S m = "geo.stage" + std::to_string(s);
    const int64_t cin = kWidths[s - 1], cout = kWidths[s];
    y = b.conv(m + ".0", y, cin, cin, 3, 2, cin);
    y = b.op(OpType::Relu, m + ".2", {b.bn(m + ".1", y, cin)});
    y = b.conv(m + ".3", y, cin, cout, 1);
    y = b.op(OpType::Relu, m + ".5", {b.bn(m + ".4", y, cout)});
    taps.push_back(y);
  }
  return taps;
}

// ---------------------------------------------------------------- MSFM

int64_t eca_kernel(int64_t c) {
  const int64_t t = int64_t(std::abs((std::log2(double(c)) + 1.0) / 2.0));
  return t % 2 ? t : t + 1;
}

S eca(NetBuilder& b, const S& m, const S& x, int64_t d) {
  S y = b.op(OpType::GlobalAveragePool, m + ".gap", {x});
  y = b.reshape(m + ".to1d", y, {1, 1, d});
  y = b.conv1d(m + ".conv", y, eca_kernel(d));
  y = b.op(OpType::Sigmoid, m + ".sigmoid", {y});
  y = b.reshape(m + ".to2d", y, {1, d, 1, 1});
  return b.op(OpType::Mul, m + ".scale", {x, y});
}

S coord_att(NetBuilder& b, const S& m, const S& x, int64_t d, int64_t h, int64_t w) {
  const int64_t mip = std::max<int64_t>(8, d / 16);
  S xh = b.op(OpType::ReduceMean, m + ".pool_h", {x}, {{"axes", std::vector<int64_t>{3}}, {"keepdims", int64_t(1)}});
  S xw = b.op(OpType::ReduceMean, m + ".pool_w", {x}, {{"axes", std::vector<int64_t>{2}}, {"keepdims", int64_t(1)}});
  xw = b.reshape(m + ".pool_w_t", xw, {1, d, w, 1});
  S y = b.op(OpType::Concat, m + ".cat", {xh, xw}, {{"axis", int64_t(2)}});
  y = b.conv(m + ".conv1", y, d, mip, 1, 1, 1, true);
  y = b.bn(m + ".bn1", y, mip);
  y = b.op(OpType::HardSwish, m + ".act", {y});
  S yh = b.op(OpType::Slice, m + ".split_h", {y},
              {{"starts", std::vector<int64_t>{0}}, {"ends", std::vector<int64_t>{h}}, {"axes", std::vector<int64_t>{2}}});
  S yw = b.op(OpType::Slice, m + ".split_w", {y},
              {{"starts", std::vector<int64_t>{h}}, {"ends", std::vector<int64_t>{h + w}}, {"axes", std::vector<int64_t>{2}}});
  yw = b.reshape(m + ".split_w_t", yw, {1, mip, 1, w});
  S ah = b.op(OpType::Sigmoid, m + ".sigmoid_h", {b.conv(m + ".conv_h", yh, mip, d, 1, 1, 1, true)});
  S aw = b.op(OpType::Sigmoid, m + ".sigmoid_w", {b.conv(m + ".conv_w", yw, mip, d, 1, 1, 1, true)});
  S o = b.op(OpType::Mul, m + ".scale_w", {x, aw});
  return b.op(OpType::Mul, m + ".scale_h", {o, ah});
}

S cross_modal_attention(NetBuilder& b, const S& m, const S& r, const S& g, int64_t d, int64_t n) {
  S q = b.op(OpType::GlobalAveragePool, m + ".gap", {r});
  q = b.reshape(m + ".q_flat", q, {1, d});
  q = b.linear(m + ".wq", q, d, d);
  q = b.op(OpType::Mul, m + ".q_scale", {q, b.constant("const." + m + ".scale", float(1.0 / std::sqrt(double(d))))});
  S k = b.reshape(m + ".k_flat", b.conv(m + ".wk", g, d, d, 1, 1, 1, true), {1, d, n});
  S v = b.reshape(m + ".v_flat", b.conv(m + ".wv", g, d, d, 1, 1, 1, true), {1, d, n});
  S scores = b.op(OpType::MatMul, m + ".scores", {b.reshape(m + ".q_row", q, {1, 1, d}), k});
  S alpha = b.op(OpType::Softmax, m + ".softmax", {scores}, {{"axis", int64_t(-1)}});
  S ctx = b.op(OpType::MatMul, m + ".context", {v, b.reshape(m + ".alpha_col", alpha, {1, n, 1})});
  ctx = b.reshape(m + ".context_flat", ctx, {1, d});
  S c = b.layer_norm(m + ".norm", b.linear(m + ".wo", ctx, d, d), d);
  return b.op(OpType::Add, m + ".residual", {r, b.reshape(m + ".expand", c, {1, d, 1, 1})});
}

S msfm(NetBuilder& b, int l, const S& f_rgb, const S& f_geo, int64_t c, int64_t h, int64_t w) {
  const S m = "msfm." + std::to_string(l);
  const int64_t d = c / 2;
  // The reduction layer is shared: one set of weights (msfm.l.reduce.*), applied to each modality.
  const auto [rw, rb] = b.conv_weights(m + ".reduce", c, d, 1, 1, true);
  auto reduce = [&](const S& x, const S& tag) { return b.conv_apply(m + ".reduce." + tag, x, rw, rb, 1, 1, 1, 1); };
  S r = reduce(f_rgb, "rgb");
  S g = reduce(f_geo, "geo");
  r = conv_bn_act(b, m + ".rgb_conv", r, d, d, 3, 1, 1, OpType::Relu, true, 1e-5f);
  g = conv_bn_act(b, m + ".geo_conv", g, d, d, 3, 1, 1, OpType::Relu, true, 1e-5f);
  r = eca(b, m + ".eca", r, d);
  g = coord_att(b, m + ".ca", g, d, h, w);
  S cross = cross_modal_attention(b, m + ".cma", r, g, d, h * w);
  S gate = b.op(OpType::Concat, m + ".gate_in", {r, g}, {{"axis", int64_t(1)}});
  gate = conv_bn_act(b, m + ".gate", gate, 2 * d, d, 1, 1, 1, OpType::Sigmoid, false, 1e-5f);
  gate = b.op(OpType::Sigmoid, m + ".gate_sigmoid", {gate});
  S a = b.op(OpType::Mul, m + ".blend_rgb", {gate, r});
  S inv = b.op(OpType::Sub, m + ".gate_inv", {b.constant("const.one", 1.f), gate});
  S bl = b.op(OpType::Mul, m + ".blend_geo", {inv, g});
  S blend = b.op(OpType::Add, m + ".blend", {a, bl});
  S y = b.op(OpType::Add, m + ".fuse_in", {blend, cross});
  return conv_bn_act(b, m + ".fuse", y, d, c, 3, 1, 1, OpType::Relu, true, 1e-5f);
}

// ---------------------------------------------------------------- bridge, decoder

S bridge(NetBuilder& b, const S& x) {
  S u = conv_bn_act(b, "bridge.down", x, 960, 128, 1, 1, 1, OpType::Gelu, true, 1e-5f);
  S v = conv_bn_act(b, "bridge.dw", u, 128, 128, 7, 1, 128, OpType::Gelu, true, 1e-5f);
  v = b.op(OpType::Dropout, "bridge.dw.3", {v}, {{"ratio", 0.2f}});
  S up = conv_bn_act(b, "bridge.up", v, 128, 960, 1, 1, 1, OpType::Relu, false, 1e-5f);
  return b.op(OpType::Add, "bridge.residual", {x, up});
}

S up_block(NetBuilder& b, int i, const S& x, const S& skip, int64_t cin, int64_t cskip, int64_t cout) {
  const S m = "decoder.up." + std::to_string(i);
  S u = b.resize2x(m + ".upsample", x);
  S s = b.conv(m + ".skip", skip, cskip, cout, 1, 1, 1, true);
  S y = b.op(OpType::Concat, m + ".cat", {u, s}, {{"axis", int64_t(1)}});
  y = b.conv(m + ".conv.0", y, cin + cout, cout, 3);
  y = b.op(OpType::Relu, m + ".conv.2", {b.bn(m + ".conv.1", y, cout)});
  y = b.conv(m + ".conv.3", y, cout, cout, 3);
  return b.op(OpType::Relu, m + ".conv.5", {b.bn(m + ".conv.4", y, cout)});
}

}  // namespace

ir::Graph build_litevilnet(const LiteViLNetOptions& o) {
  if (o.height < 32 || o.width < 32 || o.height % 32 || o.width % 32)
    fail(ErrorCategory::InvalidArgument, "LiteViLNet input size {}x{}: height and width must be positive multiples of 32",
         o.height, o.width);
  ir::Graph g;
  g.name = "LiteViLNet";
  g.producer = "vilrt models/litevilnet";
  g.metadata["input.rgb.layout"] = "NCHW RGB, normalised (x/255 - mean) / std";
  g.metadata["input.rgb.mean"] = "0.485,0.456,0.406";
  g.metadata["input.rgb.std"] = "0.229,0.224,0.225";
  g.metadata["input.geo.layout"] = "NCHW 3 channels: ADI replicated, or depth3";
  g.metadata["output.logits"] = "road logit per pixel; sigmoid gives the road probability";
  g.metadata["seed"] = std::to_string(o.seed);
  NetBuilder b(g, o.seed);
  g.add_input("rgb", {1, 3, o.height, o.width});
  g.add_input("geo", {1, 3, o.height, o.width});

  auto rgb = rgb_stream(b, "rgb");
  auto geo = geo_stream(b, "geo");
  std::vector<S> fused;
  for (int l = 0; l < 5; ++l) {
    const int64_t h = o.height >> (l + 1), w = o.width >> (l + 1);
    fused.push_back(msfm(b, l, rgb[size_t(l)], geo[size_t(l)], kWidths[l], h, w));
  }
  S x = bridge(b, fused[4]);
  x = b.conv("decoder.bottleneck", x, 960, kDecoder[0], 1, 1, 1, true);
  std::vector<S> dec;
  for (int i = 0; i < 4; ++i) {
    x = up_block(b, i, x, fused[size_t(3 - i)], kDecoder[i], kWidths[3 - i], kDecoder[i + 1]);
    dec.push_back(x);
  }
  S head = b.conv("head", x, 16, 1, 1, 1, 1, true);
  g.add_output(b.resize2x("logits", head));
  if (o.with_aux) {
    for (int j = 0; j < 3; ++j) {
      const size_t before = g.nodes.size();
      const S a = b.conv("aux." + std::to_string(j), dec[size_t(j)], kDecoder[j + 1], 1, 1, 1, 1, true);
      for (size_t k = before; k < g.nodes.size(); ++k) g.nodes[k].training_only = true;
      g.training_outputs.push_back(a);
    }
  }
  ir::verify(g);
  return g;
}

}  // namespace vilrt::models
