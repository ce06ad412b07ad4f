// libFuzzer target: plan files past the checksum (every input is re-sealed) through deserialize,
// verify, Engine::create (CPU) and one run(). Any outcome other than an accepted plan that runs or a
// vilrt::Error is a bug. A custom mutator applies the structure-aware plan mutation (plan_fuzz.h)
// half of the time and libFuzzer's byte mutations otherwise.
// Build and run: docs/plan-format.md ("Fuzzing").
#include <cstring>

#include "plan_fuzz.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vilrt::plan_fuzz::fuzz_plan_bytes({data, size});
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  if (seed % 2 == 0) {
    const auto m = vilrt::plan_fuzz::mutate_plan({data, size}, seed);
    if (!m.empty() && m.size() <= max_size) {
      std::memcpy(data, m.data(), m.size());
      return m.size();
    }
  }
  return LLVMFuzzerMutate(data, size, max_size);
}
