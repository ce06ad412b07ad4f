// vilrt/api/latency.h — the end-to-end latency breakdown of one Pipeline::process() and its summary
// over many frames (what `vilrt segment --repeat` and `vilrt bench --end-to-end` print).
//
// Stages (milliseconds, steady_clock):
//   preprocess  sensor data -> network inputs written into the context's input buffers
//               (= geometry: ADI from LiDAR or depth3 from depth, + rgb: resize and normalise)
//   upload      host -> device copies of the inputs (Vulkan, as the backend reports them) plus
//               copies of caller inputs into the arena (0 on the CPU backend: inputs are read in place)
//   model       ExecutionContext::run() minus upload and download
//   download    device -> host copies of the outputs plus copies out of the arena
//   postprocess sigmoid, resize to camera resolution, mask, heatmap, centre path, pure pursuit
//   total       process() entry to return (>= the sum; the rest is bookkeeping)
// upload/download are only measured when the Engine was loaded with EngineOptions::profile
// (Pipeline::open does that); otherwise transfers_measured is false, both are 0 and model is all
// of run().
// Thread-safety: value types and pure functions.
#pragma once

#include <span>
#include <string>

namespace vilrt {

struct Latency {
  double preprocess_ms = 0;
  double geometry_ms = 0;  // of preprocess: ADI or depth3 (camera resolution) -> geo input
  double rgb_ms = 0;       // of preprocess: camera image -> rgb input
  double upload_ms = 0;
  double model_ms = 0;
  double download_ms = 0;
  double postprocess_ms = 0;
  double total_ms = 0;
  bool transfers_measured = false;
};

// Per-field statistics over frames (each field's own median/mean/min/max).
struct LatencySummary {
  int frames = 0;
  Latency median, mean, min, max;
};
LatencySummary summarize(std::span<const Latency> frames);

// "preprocess 21.3 ms (geometry 17.9, rgb 3.4) | upload 0.0 | model 312.5 | download 0.0 |
//  postprocess 6.1 | total 340.2 ms"
std::string format_latency(const Latency& l);
// A small table: one row per stage, columns median / mean / min / max.
std::string format_latency_summary(const LatencySummary& s);

}  // namespace vilrt
