// vilrt eval --plan FILE --dataset DIR --protocol kitti|orfd — the paper's metrics over a dataset
// (KITTI road: MaxF, PRE, REC, AP, IoU; ORFD: F, PRE, REC, IoU); vilrt eval --compare PLAN_A PLAN_B
// --dataset DIR — agreement of two plans (e.g. FP16 vs FP32) on the same frames.
#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "commands.h"
#include "vilrt/error.h"
#include "vilrt/vilrt.h"

namespace vilrt::cli {

namespace {
struct EvalArgs {
  std::string plan, dataset, protocol = "kitti", geometry = "auto", backend = "auto";
  std::vector<std::string> compare;
  int threads = 0, max_frames = 0;
  bool allow_missing_geometry = false;
};

// "\r[#####.....] 3/6 um_000003" on a terminal; one plain line per frame otherwise.
ProgressFn progress_bar() {
  const bool tty = isatty(fileno(stderr));
  return [tty](int done, int total, const std::string& id) {
    if (tty) {
      const int width = 30, filled = total ? done * width / total : width;
      fmt::print(stderr, "\r[{}{}] {}/{} {:<24}", std::string(size_t(filled), '#'), std::string(size_t(width - filled), '.'),
                 done, total, id);
      if (done == total) fmt::print(stderr, "\n");
    } else {
      fmt::print(stderr, "[{}/{}] {}\n", done, total, id);
    }
    std::fflush(stderr);
  };
}

GeometryKind parse_geometry(const std::string& s) {
  if (s == "adi") return GeometryKind::Adi;
  if (s == "depth3") return GeometryKind::Depth3;
  return GeometryKind::Auto;
}

Pipeline open_pipeline(const EvalArgs& a, const std::string& plan) {
  rt::EngineOptions eo;
  eo.backend = a.backend;
  eo.threads = a.threads;
  eo.log_config = false;
  PipelineOptions po;
  po.geometry = parse_geometry(a.geometry);
  po.heatmap = false;
  po.path = false;
  Pipeline p = Pipeline::open(plan, po, eo);
  fmt::print("plan {}:\n{}", plan, p.describe());
  const auto& meta = p.engine().plan().metadata;
  if (auto it = meta.find("seed"); it != meta.end())
    fmt::print("note: the plan records weight seed {}: unless its weights came from a trained dump (export-litevilnet "
               "--weights), they are seeded random and the metrics are meaningless — they check the evaluation path, "
               "not the model\n", it->second);
  return p;
}

ProbabilityFn probability_of(Pipeline& p) {
  return [&p](const EvalSample&, const LoadedFrame& f) {
    Result r = p.process(f.frame());
    return r.prob_input;  // network resolution: KITTI resizes bilinearly to the GT, ORFD nearest
  };
}

void eval(const EvalArgs& a) {
  if (a.plan.empty() == a.compare.empty())
    fail(ErrorCategory::InvalidArgument, "eval: give either --plan FILE or --compare PLAN_A PLAN_B");
  const Protocol protocol = parse_protocol(a.protocol);
  ScanOptions so;
  so.geometry = parse_geometry(a.geometry);
  so.allow_missing_geometry = a.allow_missing_geometry;
  so.require_gt = a.compare.empty();
  DatasetScan scan = scan_dataset(a.dataset, protocol, so);
  for (const auto& n : scan.notes) fmt::print("note: {}\n", n);
  if (a.max_frames > 0 && int(scan.samples.size()) > a.max_frames) scan.samples.resize(size_t(a.max_frames));
  fmt::print("dataset {} ({} layout): {} frame(s)\n", a.dataset, to_string(protocol), scan.samples.size());

  if (!a.compare.empty()) {
    Pipeline pa = open_pipeline(a, a.compare[0]);
    Pipeline pb = open_pipeline(a, a.compare[1]);
    const CompareReport r = compare(scan.samples, probability_of(pa), probability_of(pb), 0.5f, progress_bar());
    fmt::print("A = {}\nB = {}\n{}", a.compare[0], a.compare[1], format_compare(r));
    return;
  }
  Pipeline p = open_pipeline(a, a.plan);
  const EvalReport r = evaluate(scan.samples, protocol, probability_of(p), progress_bar());
  fmt::print("{}", format_report(r));
}
}  // namespace

void add_eval(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  auto* c = app.add_subcommand("eval", "Evaluate a plan on a KITTI road / ORFD dataset, or compare two plans");
  auto* plan = c->add_option("--plan", a->plan, "compiled plan to evaluate");
  c->add_option("--compare", a->compare, "PLAN_A PLAN_B: agreement of two plans on the dataset's frames")
      ->expected(2)
      ->excludes(plan);
  c->add_option("--dataset", a->dataset,
                "dataset folder: KITTI (image_2, gt_image_2, calib, velodyne | depth_u16) or ORFD (image_data, "
                "gt_image, dense_depth, calib)")
      ->required();
  c->add_option("--protocol", a->protocol, "kitti (MaxF, AP, ... over 101 thresholds) or orfd (F, IoU at p > 0.5)")
      ->check(CLI::IsMember({"kitti", "orfd"}))
      ->default_val("kitti");
  c->add_option("--geometry", a->geometry, "auto (LiDAR when present, else depth), adi or depth3")
      ->check(CLI::IsMember({"auto", "adi", "depth3"}))
      ->default_val("auto");
  c->add_flag("--allow-missing-geometry", a->allow_missing_geometry,
              "evaluate frames without LiDAR/depth with empty geometry (an ablation, not the paper's setting)");
  c->add_option("--backend", a->backend, "auto (the plan's), cpu or vulkan")
      ->check(CLI::IsMember({"auto", "cpu", "vulkan"}))
      ->default_val("auto");
  c->add_option("--threads", a->threads, "CPU worker threads of the model (0 = one per core)")->default_val(0);
  c->add_option("--max-frames", a->max_frames, "evaluate at most N frames (0 = all)")->default_val(0);
  c->callback([a] { eval(*a); });
}

}  // namespace vilrt::cli
