// vilrt compile MODEL -o FILE.plan [--precision fp32|fp16|bf16] [--fp16] [--backend cpu|vulkan] [--fp32-node NAME]... [--verbose]
//   [--calibrate DIR]... [--calibrate-target PCT] [--calibrate-frames N] [--threads N]
#include <fmt/core.h>

#include <filesystem>

#include "commands.h"
#include "model_io.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/vilrt.h"

namespace vilrt::cli {
namespace {

struct CalibrateArgs {
  std::vector<std::string> dirs;
  double target_pct = 99.985;  // Bf16CalibrationOptions::target_agreement
  int max_frames = 0, threads = 0;
};

// The frames of every --calibrate folder (its layout from its folders: ORFD has image_data/, KITTI
// image_2/), at most max_frames per folder, frames without LiDAR or depth left out (as eval does).
std::vector<LoadedFrame> calibration_frames(const CalibrateArgs& c) {
  std::vector<LoadedFrame> frames;
  for (const auto& dir : c.dirs) {
    std::error_code ec;
    const Protocol protocol = std::filesystem::is_directory(std::filesystem::path(dir) / "image_data", ec) ? Protocol::Orfd : Protocol::Kitti;
    ScanOptions so;
    so.require_gt = false;
    DatasetScan scan = scan_dataset(dir, protocol, so);
    for (const auto& n : scan.notes) fmt::print("note: {}\n", n);
    if (c.max_frames > 0 && int(scan.samples.size()) > c.max_frames) scan.samples.resize(size_t(c.max_frames));
    fmt::print("calibration frames: {} from {} ({} layout)\n", scan.samples.size(), dir, to_string(protocol));
    for (const auto& s : scan.samples) frames.push_back(load_frame(s.files));
  }
  return frames;
}

// Compiles the FP32 reference of the same graph, then narrows the plan's BF16 convs (calibrate.h).
void calibrate(const ir::Graph& g, const compiler::CompileOptions& opts, const CalibrateArgs& c, plan::Plan& p) {
  compiler::CompileOptions ro = opts;
  ro.fp16 = ro.bf16 = ro.bf16_all_convs = false;
  ro.fp32_nodes.clear();
  ro.verbose = false;
  const plan::Plan reference = compiler::compile(g, ro).plan;
  Bf16CalibrationOptions co;
  co.target_agreement = c.target_pct / 100.0;
  co.threads = c.threads;
  co.log = [](const std::string& s) { fmt::print("{}\n", s); };
  const std::vector<LoadedFrame> frames = calibration_frames(c);
  const Bf16CalibrationReport r = calibrate_bf16(p, reference, frames, co);
  fmt::print("{}", format_calibration(r));
  if (r.agreement_final < r.target)
    fmt::print("warning: even with no conv on BF16 the plan agrees with the FP32 reference on {:.4f} % of the pixels, under the "
               "target {:.4f} %: FP16 storage alone moves that many decisions\n",
               100 * r.agreement_final, 100 * r.target);
}

}  // namespace

void add_compile(CLI::App& app) {
  struct Args {
    std::string in, out, shapes, backend = "cpu", layout = "auto", precision;
    compiler::CompileOptions opts;
    bool no_reuse = false, pad = false;
    CalibrateArgs cal;
  };
  auto a = std::make_shared<Args>();
  auto* c = app.add_subcommand("compile", "Compile a model (.vgraph or .onnx) into an execution plan");
  c->add_option("model", a->in, "model file")->required();
  c->add_option("-o,--output", a->out, "output plan file")->required();
  c->add_option("--precision", a->precision,
                "fp32 | fp16 (FP16 storage, FP32 arithmetic, FP32 islands) | bf16 (fp16 plus BF16 dot products where the CPU has "
                "them; the logits conv stays FP32); recorded in the plan")
      ->check(CLI::IsMember({"fp32", "fp16", "bf16"}));
  c->add_flag("--fp16", a->opts.fp16, "the same as --precision fp16");
  c->add_option("--backend", a->backend, "target backend")->check(CLI::IsMember({"cpu", "vulkan"}))->default_val("cpu");
  c->add_option("--layout", a->layout, "activation layout: auto (nc4hw4 for vulkan, plain for cpu), plain, packed")
      ->check(CLI::IsMember({"auto", "plain", "packed"}))->default_val("auto");
  c->add_option("--fp32-node", a->opts.fp32_nodes, "keep this source node in FP32 (repeatable)");
  c->add_flag("--no-memory-reuse", a->no_reuse, "give every buffer its own arena range (debugging)");
  c->add_flag("--pad-planes", a->pad,
              "cpu: channel planes that would lie a multiple of 4 KiB apart get 32 spare elements each (L1 set conflicts)");
  c->add_flag("-v,--verbose", a->opts.verbose, "list every rewrite");
  c->add_option("--calibrate", a->cal.dirs,
                 "bf16: choose the BF16 convs on the real frames of this KITTI / ORFD folder (repeatable): every dense conv is a "
                 "candidate, those whose BF16 rounding moves road decisions away from an FP32 compile of the same model keep FP32 "
                 "dot products")
      ->check(CLI::ExistingDirectory);
  c->add_option("--calibrate-target", a->cal.target_pct, "percent of pixels whose road decision must match the FP32 reference")
      ->check(CLI::Range(0.0, 100.0))
      ->default_val(99.985);
  c->add_option("--calibrate-frames", a->cal.max_frames, "use at most N frames of each --calibrate folder (0 = all)")->default_val(0);
  c->add_option("--threads", a->cal.threads, "CPU threads of the calibration runs (0 = one per core)")->default_val(0);
  add_shapes_option(c, a->shapes);
  c->callback([a] {
    if (!a->precision.empty()) {
      if (a->opts.fp16 && a->precision == "fp32") fail(ErrorCategory::InvalidArgument, "--fp16 and --precision fp32 contradict each other");
      a->opts.fp16 = a->precision != "fp32";
      a->opts.bf16 = a->precision == "bf16";
    }
    a->opts.backend = a->backend == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu;
    a->opts.memory_reuse = !a->no_reuse;
    a->opts.pad_planes = a->pad;
    a->opts.layout = a->layout == "plain"    ? compiler::LayoutPolicy::Plain
                     : a->layout == "packed" ? compiler::LayoutPolicy::Packed
                                             : compiler::LayoutPolicy::Auto;
    const bool calibrating = !a->cal.dirs.empty();
    if (calibrating && !a->opts.bf16)
      fail(ErrorCategory::InvalidArgument, "--calibrate chooses BF16 convs: it needs --precision bf16");
    if (calibrating && a->opts.backend != plan::Backend::Cpu)
      fail(ErrorCategory::InvalidArgument, "--calibrate measures BF16 dot products on the CPU backend: it needs --backend cpu");
    a->opts.bf16_all_convs = calibrating;
    const ir::Graph g = load_model(a->in, a->shapes);
    auto r = compiler::compile(g, a->opts);
    fmt::print("{}", compiler::format_summary(r, a->opts.verbose));
    if (calibrating) calibrate(g, a->opts, a->cal, r.plan);
    plan::save_plan(r.plan, a->out);
    fmt::print("wrote {}\n", a->out);
  });
}

}  // namespace vilrt::cli
