// `vilrt bench`'s machine-readable outputs: the --export-json document (every figure) and the
// Chrome-trace / Perfetto document of one profiled run (--trace).
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "vilrt/cpu/isa.h"
#include "vilrt/harness/bench.h"

namespace vilrt::bench {

std::string results_json(const BenchResult& r) {
  nlohmann::json j;
  j["fps_mean"] = r.fps_mean;
  j["fps_sd"] = r.fps_sd;
  j["fps_per_repeat"] = r.fps;
  const auto& l = r.latency_ms;
  j["latency_ms"] = {{"min", l.min}, {"median", l.median}, {"mean", l.mean}, {"p90", l.p90}, {"p99", l.p99}, {"max", l.max}, {"sd", l.sd}};
  j["samples_ms"] = r.samples_ms;
  j["backend"] = r.backend;
  j["precision"] = r.precision;
  j["threads"] = r.threads;
  j["shape"] = r.shape;
  j["machine"] = {{"cpu", r.cpu_model}, {"isa", r.isa}, {"device", r.device}, {"hardware_threads", cpu::cpu_features().cores}};
  j["model"] = r.model;
  j["plan_file"] = r.plan_file;
  j["plan_hash"] = fmt::format("{:016x}", r.plan_hash);
  j["engine_create_ms"] = r.engine_create_ms;
  j["kernels"] = r.kernels;
  j["gmac"] = r.gmac;
  j["end_to_end"] = r.end_to_end;
  j["inputs"] = r.input_source;
  j["cpu_ms_per_inference"] = {{"user", r.cpu_user_ms_per_run}, {"sys", r.cpu_sys_ms_per_run}};
  j["transfer_ms"] = {{"input_copy", r.input_copy_ms}, {"upload", r.upload_ms}, {"download", r.download_ms}, {"output_copy", r.output_copy_ms}};
  j["gmacs_per_s"] = r.gmacs_per_s;
  j["peak_gflops"] = r.peak_gflops;
  j["peak_fraction"] = r.peak_fraction;
  j["memory_bytes"] = {{"arena", r.arena_bytes}, {"weights", r.weight_bytes}, {"plan_weights", r.plan_weight_bytes}, {"per_context", r.context_bytes},
                       {"peak_rss", r.peak_rss_bytes}};
  j["engine"] = r.engine_line;
  if (!r.fallback_note.empty()) j["fallback"] = r.fallback_note;
  nlohmann::json outs = nlohmann::json::array();
  for (const auto& o : r.outputs) outs.push_back({{"name", o.name}, {"shape", o.shape}, {"min", o.min}, {"max", o.max}, {"mean", o.mean}});
  j["outputs"] = outs;
  if (!r.profile.empty()) {
    nlohmann::json pk = nlohmann::json::array();
    for (const auto& k : r.profile)
      pk.push_back({{"index", k.index}, {"name", k.name}, {"kind", k.kind}, {"shape", k.shape}, {"backend", k.backend}, {"ms", k.ms},
                    {"percent", k.percent}, {"gmacs_per_s", k.gmacs_per_s}, {"macs", k.macs}, {"impl", k.impl},
                    {"ms_1thread", k.ms_1thread}, {"efficiency", k.efficiency}});
    j["profile"] = {{"total_ms", r.profile_total_ms}, {"kernel_sum_ms", r.profile_kernel_sum_ms},
                    {"total_ms_1thread", r.profile_total_ms_1thread}, {"kernels", pk}};
  }
  return j.dump(1);
}

std::string trace_json(const plan::Plan& pl, const rt::RunProfile& pr, const std::string& backend) {
  // Chrome trace event format (also read by Perfetto): one complete event per kernel of the run.
  auto shape_of = [&](const plan::Kernel& k) { return k.outputs.empty() ? std::string() : shape_str(pl.bindings[k.outputs[0]].shape); };
  nlohmann::json ev = nlohmann::json::array();
  ev.push_back({{"name", "process_name"}, {"ph", "M"}, {"pid", 1}, {"args", {{"name", "vilrt " + backend}}}});
  ev.push_back({{"name", "run"}, {"ph", "X"}, {"pid", 1}, {"tid", 1}, {"ts", 0.0}, {"dur", double(pr.run_total_ns) / 1e3}, {"cat", "run"}});
  for (size_t k = 0; k < pl.kernels.size(); ++k)
    ev.push_back({{"name", pl.kernels[k].name},
                  {"cat", plan::kernel_kind_name(pl.kernels[k].kind)},
                  {"ph", "X"},
                  {"pid", 1},
                  {"tid", 2 + int(pr.kernels[k].backend)},
                  {"ts", double(pr.kernels[k].start_ns) / 1e3},
                  {"dur", double(pr.kernels[k].end_ns - pr.kernels[k].start_ns) / 1e3},
                  {"args", {{"kind", plan::kernel_kind_name(pl.kernels[k].kind)}, {"shape", shape_of(pl.kernels[k])},
                            {"gmac", pl.kernels[k].macs / 1e9}, {"index", k}}}});
  return nlohmann::json{{"traceEvents", ev}, {"displayTimeUnit", "ms"}}.dump(1);
}

}  // namespace vilrt::bench
