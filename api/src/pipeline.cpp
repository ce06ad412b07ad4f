// Pipeline: preprocess into the context's input buffers -> run -> postprocess at camera resolution.
#include "vilrt/api/pipeline.h"

#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "preprocess.h"
#include "vilrt/error.h"

namespace vilrt {

const char* to_string(GeometryKind g) noexcept {
  switch (g) {
    case GeometryKind::Auto: return "auto";
    case GeometryKind::Adi: return "adi";
    case GeometryKind::Depth3: return "depth3";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0, Clock::time_point t1) {
  return std::chrono::duration<double, std::milli>(t1 - t0).count();
}

std::string names_of(const std::vector<rt::TensorInfo>& ts) {
  std::string s;
  for (const auto& t : ts) s += (s.empty() ? "" : ", ") + t.name + " " + shape_str(t.shape);
  return s;
}

const rt::TensorInfo& find_tensor(const std::vector<rt::TensorInfo>& ts, const std::string& name, const char* what) {
  for (const auto& t : ts)
    if (t.name == name) return t;
  fail(ErrorCategory::InvalidArgument, "pipeline: the plan has no {} '{}' (its {}s: {})", what, name, what, names_of(ts));
}

// The plan's normalisation of an input, when it records a 3-channel one.
std::optional<pipeline::ChannelNormalization> plan_norm(const plan::Plan& p, const std::string& name) {
  for (const auto& in : p.inputs) {
    if (in.name != name) continue;
    if (in.mean.size() != 3 || in.std.size() != 3) return std::nullopt;
    pipeline::ChannelNormalization n;
    for (int c = 0; c < 3; ++c) {
      if (!(in.std[size_t(c)] > 0)) return std::nullopt;
      n.mean[size_t(c)] = in.mean[size_t(c)];
      n.stddev[size_t(c)] = in.std[size_t(c)];
    }
    return n;
  }
  return std::nullopt;
}

bool is_identity(const pipeline::ChannelNormalization& n) {
  for (int c = 0; c < 3; ++c)
    if (n.mean[size_t(c)] != 0.f || n.stddev[size_t(c)] != 1.f) return false;
  return true;
}

inline float stable_sigmoid(float v) {  // as pipeline::sigmoid_probabilities
  if (v >= 0) return 1.0f / (1.0f + std::exp(-v));
  const float e = std::exp(v);
  return e / (1.0f + e);
}

std::string norm_str(const pipeline::ChannelNormalization& n) {
  return fmt::format("mean {:.3f},{:.3f},{:.3f} std {:.3f},{:.3f},{:.3f}", n.mean[0], n.mean[1], n.mean[2], n.stddev[0],
                     n.stddev[1], n.stddev[2]);
}

}  // namespace

struct Pipeline::Impl {
  std::shared_ptr<const rt::Engine> engine;
  std::unique_ptr<rt::ExecutionContext> ctx;
  PipelineOptions opt;
  pipeline::AdiComputer adi;
  cv::Size input;       // W x H
  int out_h = 0, out_w = 0;
  pipeline::ChannelNormalization rgb_norm, adi_norm, depth_norm;
  std::string rgb_src, adi_src, depth_src;
  bool depth_norm_apply = false;
  detail::RgbScratch rgb_s;
  detail::AdiScratch adi_s;
  detail::DepthScratch depth_s;
  cv::Mat mask_small, heat_u8, empty_adi;
  bool last_was_adi = false;
  const cv::Mat* last_adi = nullptr;  // into `adi`

  Impl(std::shared_ptr<const rt::Engine> e, PipelineOptions o) : engine(std::move(e)), opt(std::move(o)), adi(opt.adi) {
    if (!engine) fail(ErrorCategory::InvalidArgument, "pipeline: null engine");
    const auto& rgb = find_tensor(engine->inputs(), opt.rgb_input, "input");
    const auto& geo = find_tensor(engine->inputs(), opt.geo_input, "input");
    const auto& out = find_tensor(engine->outputs(), opt.output, "output");
    auto check4 = [](const rt::TensorInfo& t, int64_t c) {
      if (t.shape.size() != 4 || t.shape[0] != 1 || t.shape[1] != c || t.shape[2] <= 0 || t.shape[3] <= 0)
        fail(ErrorCategory::InvalidArgument, "pipeline: plan tensor '{}' is {}, expected 1x{}xHxW", t.name,
             shape_str(t.shape), c);
    };
    check4(rgb, 3);
    check4(geo, 3);
    check4(out, 1);
    if (geo.shape != rgb.shape)
      fail(ErrorCategory::InvalidArgument, "pipeline: plan inputs '{}' {} and '{}' {} differ in size", rgb.name,
           shape_str(rgb.shape), geo.name, shape_str(geo.shape));
    input = cv::Size(int(rgb.shape[3]), int(rgb.shape[2]));
    out_h = int(out.shape[2]);
    out_w = int(out.shape[3]);
    if (!(opt.threshold > 0 && opt.threshold < 1))
      fail(ErrorCategory::InvalidArgument, "pipeline: threshold {} is not in (0, 1)", opt.threshold);

    const auto& p = engine->plan();
    if (opt.rgb_norm) rgb_norm = *opt.rgb_norm, rgb_src = "options";
    else if (auto n = plan_norm(p, opt.rgb_input)) rgb_norm = *n, rgb_src = "plan";
    else rgb_norm = pipeline::ChannelNormalization::imagenet(), rgb_src = "ImageNet (plan has none)";
    const auto geo_plan = plan_norm(p, opt.geo_input);
    if (opt.geo_norm) {
      adi_norm = depth_norm = *opt.geo_norm;
      adi_src = depth_src = "options";
    } else if (geo_plan) {
      adi_norm = depth_norm = *geo_plan;
      adi_src = depth_src = "plan";
    } else {
      adi_norm = pipeline::ChannelNormalization::imagenet();
      adi_src = "pipeline default, ImageNet (plan has none)";
      depth_norm = pipeline::ChannelNormalization::identity();
      depth_src = "none, depth3 is in [-1, 1] (plan has none)";
    }
    depth_norm_apply = !is_identity(depth_norm);
    ctx = engine->create_context();
  }

  GeometryKind pick_geometry(const Frame& f) const {
    GeometryKind g = opt.geometry;
    if (g == GeometryKind::Auto) {
      if (f.has_lidar()) g = GeometryKind::Adi;
      else if (f.has_depth()) g = GeometryKind::Depth3;
      else if (f.empty_geometry) g = GeometryKind::Adi;
      else
        fail(ErrorCategory::InvalidArgument,
             "pipeline: the frame has neither LiDAR (points + velo_to_image) nor depth (set Frame::empty_geometry to run "
             "without geometry)");
    }
    if (!f.empty_geometry) {
      if (g == GeometryKind::Adi && !f.has_lidar())
        fail(ErrorCategory::InvalidArgument, "pipeline: geometry adi needs LiDAR points and velo_to_image in the frame");
      if (g == GeometryKind::Depth3 && !f.has_depth())
        fail(ErrorCategory::InvalidArgument, "pipeline: geometry depth3 needs a depth image in the frame");
    }
    return g;
  }

  void process(const Frame& f, Result& r) {
    const auto t0 = Clock::now();
    if (f.bgr.empty() || f.bgr.type() != CV_8UC3)
      fail(ErrorCategory::InvalidArgument, "pipeline: the frame image must be a non-empty 8-bit 3-channel BGR image");
    const cv::Size cam = f.bgr.size();
    const GeometryKind g = pick_geometry(f);
    r.camera_size = cam;
    r.input_size = input;
    r.geometry = g;
    last_was_adi = false;

    // preprocess: geometry, then rgb, straight into the context's input buffers
    std::span<float> geo = ctx->input_buffer(opt.geo_input);
    if (g == GeometryKind::Adi) {
      const cv::Mat* a = nullptr;
      if (f.empty_geometry && !f.has_lidar()) {
        empty_adi.create(cam, CV_32F);
        empty_adi.setTo(0);
        a = &empty_adi;
      } else {
        a = &adi.compute(f.points, *f.velo_to_image, cam);
        last_adi = a;
        last_was_adi = true;
      }
      detail::fill_adi(*a, input, adi_norm, adi_s, geo);
    } else {
      cv::Mat none;
      const cv::Mat* d = &f.depth_mm;
      if (f.empty_geometry && !f.has_depth()) {
        none = cv::Mat::zeros(input, CV_32F);
        d = &none;
      }
      detail::fill_depth3(*d, input, opt.depth3, depth_norm_apply ? &depth_norm : nullptr, depth_s, geo);
    }
    const auto t1 = Clock::now();
    detail::fill_rgb(f.bgr, input, rgb_norm, rgb_s, ctx->input_buffer(opt.rgb_input));
    const auto t2 = Clock::now();

    // model
    const bool prof = engine->options().profile;
    const rt::RunProfile& pr = ctx->profile();
    const int64_t up0 = pr.upload_ns, down0 = pr.download_ns;
    ctx->run();
    const auto t3 = Clock::now();
    double upload = 0, download = 0;
    if (prof) {
      // Backends add their transfer time to the profile; take this run's share.
      auto delta = [](int64_t before, int64_t after) { return after >= before ? after - before : after; };
      upload = double(delta(up0, pr.upload_ns) + pr.input_copy_ns) / 1e6;
      download = double(delta(down0, pr.download_ns) + pr.output_copy_ns) / 1e6;
    }

    // postprocess
    const std::span<const float> logits = ctx->output(opt.output);
    r.prob_input.create(out_h, out_w, CV_32F);
    float* po = r.prob_input.ptr<float>();
    size_t nonfinite = 0;
    for (size_t i = 0; i < logits.size(); ++i) {
      nonfinite += std::isfinite(logits[i]) ? 0 : 1;
      po[i] = stable_sigmoid(logits[i]);
    }
    r.nonfinite_logits = nonfinite;
    if (r.prob_input.size() != cam) cv::resize(r.prob_input, r.prob, cam, 0, 0, cv::INTER_LINEAR);
    else r.prob_input.copyTo(r.prob);
    mask_small.create(out_h, out_w, CV_8U);
    uint8_t* mo = mask_small.ptr<uint8_t>();
    for (size_t i = 0; i < logits.size(); ++i) mo[i] = po[i] > opt.threshold ? 255 : 0;
    if (mask_small.size() != cam) cv::resize(mask_small, r.mask, cam, 0, 0, cv::INTER_NEAREST);
    else mask_small.copyTo(r.mask);
    if (opt.heatmap) {
      r.prob.convertTo(heat_u8, CV_8U, 255.0);
      cv::applyColorMap(heat_u8, r.heatmap, opt.heatmap_colormap);
    } else {
      r.heatmap.release();
    }
    if (opt.path) {
      r.path = pipeline::extract_center_path(r.mask, opt.path_options);
      const auto k = f.camera ? f.camera : opt.camera;
      r.command = k ? pipeline::pure_pursuit(r.path, *k, opt.pursuit) : pipeline::DriveCommand{};
    } else {
      r.path = {};
      r.command = {};
    }
    const auto t4 = Clock::now();

    Latency& l = r.latency;
    l.geometry_ms = ms_since(t0, t1);
    l.rgb_ms = ms_since(t1, t2);
    l.preprocess_ms = ms_since(t0, t2);
    l.upload_ms = upload;
    l.download_ms = download;
    l.model_ms = std::max(0.0, ms_since(t2, t3) - upload - download);
    l.postprocess_ms = ms_since(t3, t4);
    l.total_ms = ms_since(t0, t4);
    l.transfers_measured = prof;
  }
};

Pipeline::Pipeline(std::shared_ptr<const rt::Engine> engine, PipelineOptions options)
    : impl_(std::make_unique<Impl>(std::move(engine), std::move(options))) {}

Pipeline Pipeline::open(const std::filesystem::path& plan_file, PipelineOptions options, rt::EngineOptions engine) {
  engine.profile = true;
  return Pipeline(rt::Engine::load(plan_file, engine), std::move(options));
}

Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

Result Pipeline::process(const Frame& frame) {
  Result r;
  impl_->process(frame, r);
  return r;
}

void Pipeline::process(const Frame& frame, Result& out) { impl_->process(frame, out); }

const rt::Engine& Pipeline::engine() const { return *impl_->engine; }
std::shared_ptr<const rt::Engine> Pipeline::engine_ptr() const { return impl_->engine; }
const PipelineOptions& Pipeline::options() const { return impl_->opt; }
cv::Size Pipeline::input_size() const { return impl_->input; }
const pipeline::ChannelNormalization& Pipeline::rgb_norm() const { return impl_->rgb_norm; }

const pipeline::ChannelNormalization& Pipeline::geo_norm(GeometryKind g) const {
  return g == GeometryKind::Depth3 ? impl_->depth_norm : impl_->adi_norm;
}

std::string Pipeline::geo_norm_source(GeometryKind g) const {
  return g == GeometryKind::Depth3 ? impl_->depth_src : impl_->adi_src;
}

std::string Pipeline::describe() const {
  const Impl& m = *impl_;
  const auto& p = m.engine->plan();
  std::string s;
  s += fmt::format("plan      {} ({}{}), input {}x{} (HxW)\n", p.model_name.empty() ? "?" : p.model_name,
                   p.fp16 ? "FP16" : "FP32", p.metadata.count("seed") ? ", weight seed " + p.metadata.at("seed") : "",
                   m.input.height, m.input.width);
  s += fmt::format("{}\n", m.engine->describe());
  s += fmt::format("rgb norm  {} [{}]\n", norm_str(m.rgb_norm), m.rgb_src);
  s += fmt::format("geo norm  adi: {} [{}]; depth3: {} [{}]\n", norm_str(m.adi_norm), m.adi_src, norm_str(m.depth_norm),
                   m.depth_src);
  s += fmt::format("geometry  {} (ADI threads {}), threshold {:.2f}, path {}, heatmap {}\n", to_string(m.opt.geometry),
                   m.opt.adi.num_threads, m.opt.threshold, m.opt.path ? "on" : "off", m.opt.heatmap ? "on" : "off");
  return s;
}

std::span<const float> Pipeline::last_input(std::string_view name) const {
  const auto& e = *impl_->engine;
  const auto& t = e.inputs().at(e.input_index(name));
  // input_buffer() only selects the context's own buffer, which is the one the pipeline fills.
  std::span<float> b = impl_->ctx->input_buffer(name);
  return {b.data(), size_t(numel(t.shape))};
}

const cv::Mat& Pipeline::last_adi() const {
  static const cv::Mat none;
  return impl_->last_was_adi && impl_->last_adi ? *impl_->last_adi : none;
}

std::vector<Latency> time_end_to_end(Pipeline& pipeline, const Frame& frame, int warmup, int iterations) {
  if (warmup < 0 || iterations < 1)
    fail(ErrorCategory::InvalidArgument, "time_end_to_end: warmup {} / iterations {} (need >= 0 / >= 1)", warmup,
         iterations);
  Result r;
  for (int i = 0; i < warmup; ++i) pipeline.process(frame, r);
  std::vector<Latency> out;
  out.reserve(size_t(iterations));
  for (int i = 0; i < iterations; ++i) {
    pipeline.process(frame, r);
    out.push_back(r.latency);
  }
  return out;
}

}  // namespace vilrt
