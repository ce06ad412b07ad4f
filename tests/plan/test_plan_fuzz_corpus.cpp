// Replay of the plan fuzz corpus (tests/plan/fuzz/corpus: seed-* and repro-* from
// make_plan_fuzz_seeds, crash-* / timeout-* inputs that once failed fuzz_plan_load) through the fuzz
// entry point: every file is refused with a vilrt::Error or runs; every repro-* is refused. Then a fixed, seeded sweep of the
// structure-aware mutator over every accepted seed, through the same entry point.
#include <gtest/gtest.h>

#include <filesystem>

#include "fuzz/plan_fuzz.h"
#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"

namespace fs = std::filesystem;
using vilrt::plan_fuzz::Outcome;

namespace {

std::vector<fs::path> corpus() {
  const fs::path dir = fs::path(VILRT_SOURCE_DIR) / "tests" / "plan" / "fuzz" / "corpus";
  std::vector<fs::path> v;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

Outcome run_one(const std::vector<uint8_t>& bytes, const std::string& what) {
  try {
    return vilrt::plan_fuzz::fuzz_plan_bytes(bytes);
  } catch (const std::exception& x) {
    ADD_FAILURE() << what << ": exception other than vilrt::Error escaped: " << x.what();
  }
  return Outcome::Rejected;
}

TEST(plan_fuzz_corpus, EveryFileIsRefusedOrRuns) {
  size_t files = 0, ran = 0, seeds_ran = 0, refused = 0;
  for (const auto& f : corpus()) {
    ++files;
    const Outcome o = run_one(vilrt::ir::read_file_bytes(f), f.string());
    if (f.filename().string().rfind("repro-", 0) == 0) EXPECT_EQ(o, Outcome::Rejected) << f << " got past verify()";
    if (o == Outcome::Ran) {
      ++ran;
      seeds_ran += f.filename().string().rfind("seed-", 0) == 0;
    } else {
      ++refused;
    }
  }
  std::printf("corpus: %zu files, %zu ran, %zu refused with vilrt::Error\n", files, ran, refused);
  EXPECT_GE(seeds_ran, 9u) << "every seed plan must load and run";
  EXPECT_GT(refused, 0u) << "the corpus holds refused inputs (reproducers)";
}

TEST(plan_fuzz_corpus, SeededMutationsAreRefusedOrRun) {
  size_t mutants = 0, ran = 0;
  for (const auto& f : corpus()) {
    if (f.filename().string().rfind("seed-", 0) != 0) continue;
    const auto bytes = vilrt::ir::read_file_bytes(f);
    for (uint64_t seed = 1; seed <= 150; ++seed) {
      const auto m = vilrt::plan_fuzz::mutate_plan(bytes, seed);
      ASSERT_FALSE(m.empty()) << f << ": seed plans deserialize";
      ++mutants;
      ran += run_one(m, f.string() + " mutation " + std::to_string(seed)) == Outcome::Ran;
    }
  }
  std::printf("mutants: %zu, %zu accepted and ran\n", mutants, ran);
  EXPECT_GT(mutants, 1000u);
  EXPECT_LT(ran, mutants) << "some mutations must be refused";
}

}  // namespace
