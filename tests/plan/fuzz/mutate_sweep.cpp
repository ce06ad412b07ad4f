// plan_mutate_sweep CORPUS_DIR SEED COUNT [CRASH_FILE]: a libFuzzer-free stress run of the plan
// loader for builds without clang: COUNT structure-aware mutations (plan_fuzz.h; each applied to a
// seed or, half of the time, to an earlier accepted mutant) through the same entry point as the
// fuzz target. On a crash signal or an escaped non-vilrt exception the current input is written to
// CRASH_FILE (default crash-sweep.plan) before the process dies. Prints executions and outcomes.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <random>
#include <unistd.h>

#include <fcntl.h>

#include "plan_fuzz.h"
#include "vilrt/ir/serialize.h"

namespace {
std::vector<uint8_t> g_current;
const char* g_crash_file = "crash-sweep.plan";

void dump_current() {
  const int fd = ::open(g_crash_file, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ssize_t n = ::write(fd, g_current.data(), g_current.size());
    (void)n;
    ::close(fd);
  }
}
void on_signal(int sig) {
  dump_current();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace vilrt;
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR SEED COUNT [CRASH_FILE]\n", argv[0]);
    return 2;
  }
  if (argc > 4) g_crash_file = argv[4];
  std::vector<std::vector<uint8_t>> pool;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.is_regular_file() && e.path().filename().string().rfind("seed-", 0) == 0) pool.push_back(ir::read_file_bytes(e.path()));
  if (pool.empty()) return 2;
  const size_t seeds = pool.size();
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(s, on_signal);
  std::mt19937_64 r(std::strtoull(argv[2], nullptr, 10));
  const uint64_t count = std::strtoull(argv[3], nullptr, 10);
  uint64_t ran = 0, refused = 0;
  for (uint64_t i = 0; i < count; ++i) {
    const auto& base = r() % 2 ? pool[r() % seeds] : pool[r() % pool.size()];
    g_current = plan_fuzz::mutate_plan(base, r());
    if (g_current.empty()) continue;
    try {
      if (plan_fuzz::fuzz_plan_bytes(g_current) == plan_fuzz::Outcome::Ran) {
        ++ran;
        if (pool.size() < 4096) pool.push_back(g_current);
      } else {
        ++refused;
      }
    } catch (const std::exception& x) {
      dump_current();
      std::fprintf(stderr, "execution %llu: exception other than vilrt::Error: %s (input in %s)\n", (unsigned long long)i, x.what(),
                   g_crash_file);
      return 1;
    }
  }
  std::printf("executions %llu: ran %llu, refused %llu, accepted-mutant pool %zu\n", (unsigned long long)count,
              (unsigned long long)ran, (unsigned long long)refused, pool.size());
  return 0;
}
