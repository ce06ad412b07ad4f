// The plan-loader fuzz entry point, shared by the libFuzzer target (fuzz_plan_load.cpp, opt-in
// VILRT_FUZZ build) and the replay test of the committed corpus (test_plan_fuzz_corpus.cpp).
// Thread-safety: none needed (one call at a time). Failure: any outcome other than a vilrt::Error
// from deserialize/verify/Engine::create/run (a crash, a sanitizer report, another exception type)
// is a bug; fuzz_plan_bytes lets such exceptions escape so the caller sees them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace vilrt::plan_fuzz {

enum class Outcome { Rejected, Ran };

// The bytes as a plan file past the checksum: header payload size and checksum are rewritten
// (plan::reseal), then deserialize + verify; an accepted plan gets Engine::create (CPU, one thread,
// 256 MiB budget) and one run() on constant inputs.
Outcome fuzz_plan_bytes(std::span<const uint8_t> bytes);

// Structure-aware mutation: deserializes `bytes` (empty result when they are not an accepted plan),
// changes one numeric field of a random kernel / binding / buffer / weight / I/O tensor / memory
// plan or reorders kernels, and serializes (resealed). Deterministic in `seed`.
std::vector<uint8_t> mutate_plan(std::span<const uint8_t> bytes, uint64_t seed);

}  // namespace vilrt::plan_fuzz
