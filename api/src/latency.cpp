#include "vilrt/api/latency.h"

#include <algorithm>
#include <vector>

#include <fmt/format.h>

namespace vilrt {

namespace {

struct Field {
  const char* name;
  double Latency::*member;
};
constexpr Field kFields[] = {
    {"preprocess", &Latency::preprocess_ms}, {"  geometry", &Latency::geometry_ms}, {"  rgb", &Latency::rgb_ms},
    {"upload", &Latency::upload_ms},         {"model", &Latency::model_ms},         {"download", &Latency::download_ms},
    {"postprocess", &Latency::postprocess_ms}, {"total", &Latency::total_ms},
};

}  // namespace

LatencySummary summarize(std::span<const Latency> frames) {
  LatencySummary s;
  s.frames = int(frames.size());
  if (frames.empty()) return s;
  bool measured = true;
  for (const auto& f : frames) measured &= f.transfers_measured;
  for (const auto& fd : kFields) {
    std::vector<double> v;
    v.reserve(frames.size());
    for (const auto& f : frames) v.push_back(f.*fd.member);
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    s.median.*fd.member = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    double sum = 0;
    for (double x : v) sum += x;
    s.mean.*fd.member = sum / double(n);
    s.min.*fd.member = v.front();
    s.max.*fd.member = v.back();
  }
  s.median.transfers_measured = s.mean.transfers_measured = s.min.transfers_measured = s.max.transfers_measured =
      measured;
  return s;
}

std::string format_latency(const Latency& l) {
  return fmt::format(
      "preprocess {:.1f} ms (geometry {:.1f}, rgb {:.1f}) | upload {} | model {:.1f} | download {} | postprocess "
      "{:.1f} | total {:.1f} ms",
      l.preprocess_ms, l.geometry_ms, l.rgb_ms, l.transfers_measured ? fmt::format("{:.2f}", l.upload_ms) : "n/m",
      l.model_ms, l.transfers_measured ? fmt::format("{:.2f}", l.download_ms) : "n/m", l.postprocess_ms, l.total_ms);
}

std::string format_latency_summary(const LatencySummary& s) {
  std::string out = fmt::format("{:<12} {:>9} {:>9} {:>9} {:>9}   ({} frames, ms)\n", "stage", "median", "mean", "min",
                                "max", s.frames);
  for (const auto& f : kFields) {
    const bool transfer = f.member == &Latency::upload_ms || f.member == &Latency::download_ms;
    if (transfer && !s.median.transfers_measured) {
      out += fmt::format("{:<12} {:>9}\n", f.name, "not measured");
      continue;
    }
    out += fmt::format("{:<12} {:>9.2f} {:>9.2f} {:>9.2f} {:>9.2f}\n", f.name, s.median.*f.member, s.mean.*f.member,
                       s.min.*f.member, s.max.*f.member);
  }
  return out;
}

}  // namespace vilrt
