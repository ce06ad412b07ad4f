// The `vilrt eval` dataset driver: dataset scan, metric accumulation over a ProbabilityFn, comparison.
#include "vilrt/api/eval.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/pipeline/ground_truth.h"
#include "vilrt/pipeline/postprocess.h"

namespace fs = std::filesystem;

namespace vilrt {

const char* to_string(Protocol p) noexcept { return p == Protocol::Kitti ? "kitti" : "orfd"; }

Protocol parse_protocol(const std::string& s) {
  if (s == "kitti") return Protocol::Kitti;
  if (s == "orfd") return Protocol::Orfd;
  fail(ErrorCategory::InvalidArgument, "protocol '{}': expected kitti or orfd", s);
}

namespace {

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

std::vector<fs::path> pngs_in(const fs::path& dir) {
  std::vector<fs::path> v;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".png") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

void require_dir(const fs::path& d, const char* what) {
  std::error_code ec;
  if (!fs::is_directory(d, ec)) fail(ErrorCategory::Io, "dataset: {} '{}' does not exist or is not a directory", what, d.string());
}

// KITTI road: image_2/<cat>_<n>.png -> gt_image_2/<cat>_road_<n>.png
fs::path kitti_gt_for(const fs::path& root, const std::string& stem) {
  const size_t u = stem.find('_');
  if (u == std::string::npos) return root / "gt_image_2" / (stem + "_road.png");
  return root / "gt_image_2" / (stem.substr(0, u) + "_road" + stem.substr(u) + ".png");
}

void scan_kitti(const fs::path& root, const ScanOptions& o, DatasetScan& s) {
  require_dir(root / "image_2", "image folder");
  for (const auto& img : pngs_in(root / "image_2")) {
    const std::string id = img.stem().string();
    EvalSample e;
    e.files.id = id;
    e.files.rgb = img;
    const fs::path gt = kitti_gt_for(root, id);
    if (is_file(gt)) e.gt = gt;
    else if (o.require_gt) {
      s.notes.push_back(fmt::format("{}: left out, no ground truth {}", id, gt.string()));
      continue;
    }
    const fs::path calib = root / "calib" / (id + ".txt");
    if (is_file(calib)) e.files.calib = calib;
    const fs::path bin = root / "velodyne" / (id + ".bin"), depth = root / "depth_u16" / (id + ".png");
    const bool want_lidar = o.geometry != GeometryKind::Depth3, want_depth = o.geometry != GeometryKind::Adi;
    if (want_lidar && is_file(bin) && !e.files.calib.empty()) {
      e.files.lidar = bin;
    } else if (want_depth && is_file(depth)) {
      e.files.depth = depth;
      e.files.depth_format = DepthFormat::KittiU16;
    } else if (o.allow_missing_geometry) {
      e.files.empty_geometry = true;
      s.notes.push_back(fmt::format("{}: no geometry ({}{}), evaluated with empty geometry", id,
                                    want_lidar ? bin.string() + (is_file(bin) ? " without calib" : "") : "",
                                    want_depth ? (want_lidar ? ", " : "") + depth.string() : ""));
    } else {
      s.notes.push_back(fmt::format("{}: left out, no geometry ({}{}{})", id,
                                    want_lidar ? bin.string() : "", want_lidar && is_file(bin) ? " without calib " + calib.string() : "",
                                    want_depth ? (want_lidar ? ", " : "") + depth.string() : ""));
      continue;
    }
    s.samples.push_back(std::move(e));
  }
}

// ORFD: <seq>/image_data/<ts>.png -> gt_image/<ts>_fillcolor.png, dense_depth/<ts>.png, calib/<ts>.txt.
// `root` is one sequence folder, or a folder of sequence folders.
void scan_orfd_seq(const fs::path& seq, const std::string& prefix, const ScanOptions& o, DatasetScan& s) {
  if (o.geometry == GeometryKind::Adi)
    fail(ErrorCategory::Unsupported, "dataset '{}': ORFD LiDAR scans are not read; use the dense_depth (depth3) geometry",
         seq.string());
  for (const auto& img : pngs_in(seq / "image_data")) {
    const std::string ts = img.stem().string(), id = prefix + ts;
    EvalSample e;
    e.files.id = id;
    e.files.rgb = img;
    const fs::path gt = seq / "gt_image" / (ts + "_fillcolor.png");
    if (is_file(gt)) e.gt = gt;
    else if (o.require_gt) {
      s.notes.push_back(fmt::format("{}: left out, no ground truth {}", id, gt.string()));
      continue;
    }
    const fs::path calib = seq / "calib" / (ts + ".txt");
    if (is_file(calib)) e.files.calib = calib;
    const fs::path depth = seq / "dense_depth" / (ts + ".png");
    if (is_file(depth)) {
      e.files.depth = depth;
      e.files.depth_format = DepthFormat::OrfdDense;
    } else if (o.allow_missing_geometry) {
      e.files.empty_geometry = true;
      s.notes.push_back(fmt::format("{}: no geometry ({}), evaluated with empty geometry", id, depth.string()));
    } else {
      s.notes.push_back(fmt::format("{}: left out, no geometry ({})", id, depth.string()));
      continue;
    }
    s.samples.push_back(std::move(e));
  }
}

void scan_orfd(const fs::path& root, const ScanOptions& o, DatasetScan& s) {
  std::error_code ec;
  if (fs::is_directory(root / "image_data", ec)) return scan_orfd_seq(root, "", o, s);
  std::vector<fs::path> seqs;
  for (const auto& e : fs::directory_iterator(root, ec))
    if (e.is_directory() && fs::is_directory(e.path() / "image_data")) seqs.push_back(e.path());
  if (seqs.empty())
    fail(ErrorCategory::Io, "dataset '{}': no image_data folder (ORFD layout: [<seq>/]image_data, gt_image, dense_depth, calib)",
         root.string());
  std::sort(seqs.begin(), seqs.end());
  for (const auto& q : seqs) scan_orfd_seq(q, q.filename().string() + "/", o, s);
}

void check_prob(const cv::Mat& p, const std::string& id) {
  if (p.empty() || p.type() != CV_32F)
    fail(ErrorCategory::InvalidArgument, "frame {}: the probability map must be a non-empty CV_32F map", id);
}

}  // namespace

DatasetScan scan_dataset(const fs::path& dir, Protocol protocol, const ScanOptions& options) {
  require_dir(dir, "dataset folder");
  DatasetScan s;
  s.protocol = protocol;
  if (protocol == Protocol::Kitti) scan_kitti(dir, options, s);
  else scan_orfd(dir, options, s);
  if (s.samples.empty()) {
    std::string why;
    for (size_t i = 0; i < s.notes.size() && i < 5; ++i) why += "\n  " + s.notes[i];
    if (s.notes.size() > 5) why += fmt::format("\n  ... and {} more", s.notes.size() - 5);
    fail(ErrorCategory::InvalidArgument, "dataset '{}' ({} layout): no frame to evaluate{}", dir.string(),
         to_string(protocol), why.empty() ? " (no images)" : why);
  }
  return s;
}

EvalReport evaluate(const std::vector<EvalSample>& samples, Protocol protocol, const ProbabilityFn& probability,
                    const ProgressFn& progress) {
  pipeline::KittiRoadEvaluator kitti(101);
  pipeline::OrfdEvaluator orfd(0.5f);
  EvalReport r;
  r.protocol = protocol;
  const int total = int(samples.size());
  for (int i = 0; i < total; ++i) {
    const EvalSample& s = samples[size_t(i)];
    if (s.gt.empty()) fail(ErrorCategory::InvalidArgument, "frame {}: no ground truth to evaluate against", s.files.id);
    const LoadedFrame f = load_frame(s.files);
    const cv::Mat prob = probability(s, f);
    check_prob(prob, f.id);
    if (protocol == Protocol::Kitti) {
      const auto gt = pipeline::read_kitti_road_gt(s.gt);
      kitti.add(pipeline::resize_probability(prob, gt.road.size()), gt);
    } else {
      orfd.add(prob, pipeline::read_orfd_gt(s.gt));
    }
    ++r.frames;
    if (progress) progress(i + 1, total, f.id);
  }
  if (protocol == Protocol::Kitti) r.kitti = kitti.scores();
  else r.orfd = orfd.scores();
  return r;
}

std::string format_report(const EvalReport& r) {
  auto pct = [](double v) { return std::isnan(v) ? std::string("n/a") : fmt::format("{:.2f}", 100.0 * v); };
  if (r.protocol == Protocol::Kitti) {
    const auto& k = r.kitti;
    return fmt::format(
        "KITTI road protocol, {} frame(s), 101 thresholds, pixel counts over the whole set\n"
        "  MaxF {} %  PRE {} %  REC {} %  AP {} %  IoU {} %  (at threshold {:.2f})\n"
        "  at that threshold: TP {}  FP {}  FN {}  TN {}  (road pixels {}, non-road {})\n",
        r.frames, pct(k.max_f), pct(k.precision), pct(k.recall), pct(k.average_precision), pct(k.iou), k.best_threshold,
        k.tp, k.fp, k.fn, k.tn, k.positives, k.negatives);
  }
  const auto& o = r.orfd;
  return fmt::format(
      "ORFD protocol, {} frame(s), road where p > 0.5, nearest resize to the ground truth, one confusion matrix\n"
      "  F {} %  PRE {} %  REC {} %  IoU {} %\n"
      "  TP {}  FP {}  FN {}  TN {}\n",
      r.frames, pct(o.f_score), pct(o.precision), pct(o.recall), pct(o.iou), o.tp, o.fp, o.fn, o.tn);
}

CompareReport compare(const std::vector<EvalSample>& samples, const ProbabilityFn& a, const ProbabilityFn& b,
                      float threshold, const ProgressFn& progress) {
  CompareReport r;
  r.threshold = threshold;
  double abs_sum = 0;
  const int total = int(samples.size());
  for (int i = 0; i < total; ++i) {
    const EvalSample& s = samples[size_t(i)];
    const LoadedFrame f = load_frame(s.files);
    const cv::Mat pa = a(s, f), pb = b(s, f);
    check_prob(pa, f.id);
    check_prob(pb, f.id);
    if (pa.size() != pb.size())
      fail(ErrorCategory::InvalidArgument, "frame {}: the two probability maps are {}x{} and {}x{}", f.id, pa.cols, pa.rows,
           pb.cols, pb.rows);
    const auto c = pipeline::compare_probabilities(pa, pb, threshold);
    r.pixels += c.pixels;
    r.disagreements += c.disagreements;
    r.max_abs_diff = std::max(r.max_abs_diff, c.max_abs_diff);
    abs_sum += c.mean_abs_diff * double(c.pixels);
    if (r.frames == 0 || c.decision_agreement < r.worst_frame_agreement) {
      r.worst_frame_agreement = c.decision_agreement;
      r.worst_frame = f.id;
    }
    ++r.frames;
    if (progress) progress(i + 1, total, f.id);
  }
  if (r.pixels) {
    r.decision_agreement = 1.0 - double(r.disagreements) / double(r.pixels);
    r.mean_abs_diff = abs_sum / double(r.pixels);
  }
  return r;
}

std::string format_compare(const CompareReport& r) {
  return fmt::format(
      "agreement over {} frame(s), {} pixels: decisions (p > {:.2f}) agree on {:.4f} % ({} differ); "
      "|p_a - p_b| max {:.3g}, mean {:.3g}; worst frame {} ({:.4f} %)\n",
      r.frames, r.pixels, r.threshold, 100.0 * r.decision_agreement, r.disagreements, r.max_abs_diff, r.mean_abs_diff, r.worst_frame,
      100.0 * r.worst_frame_agreement);
}

}  // namespace vilrt
