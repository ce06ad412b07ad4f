// vilrt/vilrt.h — the embedding API in one include: engines from plan files or memory, the
// Pipeline (frame -> mask, confidence, path, drive command, latency), frame files, evaluation.
//
// Link: find_package(vilrt REQUIRED) then target_link_libraries(app PRIVATE vilrt::vilrt)
// (docs/robot.md).
// Ownership: engines are shared_ptr<const rt::Engine>, shared by any number of Pipelines.
// Thread-safety: an Engine is immutable and shareable; a Pipeline is one stream.
// Failure: vilrt::Error (vilrt/error.h) — Io naming the file for unreadable / corrupt plans,
// InvalidModel for a plan failing verification, Device for an unavailable backend.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "vilrt/error.h"
#include "vilrt/api/calibrate.h"
#include "vilrt/api/eval.h"
#include "vilrt/api/frame_io.h"
#include "vilrt/api/latency.h"
#include "vilrt/api/pipeline.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {

// Version of the library ("0.1.0").
const char* version() noexcept;

// A plan file, verified and prepared for the backend in `options` (rt::Engine::load).
std::shared_ptr<const rt::Engine> load_engine(const std::filesystem::path& plan_file,
                                              const rt::EngineOptions& options = {});
// The bytes of a plan file already in memory (embedded in the application, read from flash...);
// `origin` names them in error messages. The bytes are not retained.
std::shared_ptr<const rt::Engine> load_engine(std::span<const uint8_t> plan_bytes, const rt::EngineOptions& options = {},
                                              const std::string& origin = "<memory>");

}  // namespace vilrt
