// sensor_sweep CORPUS SEED COUNT — a libFuzzer-free stress run of the sensor fuzz entry point
// (sensor_fuzz.h) for gcc builds: COUNT inputs, each a corpus file with 1-8 random byte mutations
// (bit flip, byte set, insert, erase, truncate, duplicate a span, an interesting value), seeded.
// Any outcome other than acceptance or a vilrt::Error aborts with the input written to
// sensor-sweep-crash.bin. Prints the count per reader and outcome. Not coverage-guided: the
// libFuzzer target fuzz_sensors is (docs/reliability.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "sensor_fuzz.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: sensor_sweep CORPUS SEED COUNT\n");
    return 2;
  }
  std::vector<std::string> seeds;
  for (const auto& e : std::filesystem::directory_iterator(argv[1])) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    seeds.emplace_back((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  if (seeds.empty()) {
    std::fprintf(stderr, "sensor_sweep: no files in %s\n", argv[1]);
    return 2;
  }
  std::mt19937_64 rng(std::stoull(argv[2]));
  const long count = std::stol(argv[3]);
  auto pick = [&](size_t n) { return n ? size_t(rng() % n) : 0; };
  const char interesting[] = {0, 1, 0x7f, char(0x80), char(0xff), '\n', ':', ' ', '-', 'e', '.', '9'};
  std::map<std::string, std::pair<long, long>> stats;
  for (long i = 0; i < count; ++i) {
    std::string s = seeds[pick(seeds.size())];
    const int muts = 1 + int(rng() % 8);
    for (int m = 0; m < muts; ++m) {
      const size_t at = pick(s.size() + 1);
      switch (rng() % 7) {
        case 0: if (!s.empty()) s[pick(s.size())] ^= char(1u << (rng() % 8)); break;
        case 1: if (!s.empty()) s[pick(s.size())] = char(rng()); break;
        case 2: s.insert(at, 1 + pick(8), char(rng())); break;
        case 3: if (!s.empty()) s.erase(pick(s.size()), 1 + pick(16)); break;
        case 4: s.resize(pick(s.size() + 1)); break;
        case 5: if (!s.empty()) { const size_t a = pick(s.size()); s.insert(at, s.substr(a, 1 + pick(32))); } break;
        case 6: if (!s.empty()) s[pick(s.size())] = interesting[rng() % sizeof(interesting)]; break;
      }
    }
    if (s.size() > (1u << 20)) s.resize(1u << 20);
    try {
      const auto r = vilrt::fuzz::fuzz_sensor_input(reinterpret_cast<const uint8_t*>(s.data()), s.size());
      const std::string name = s.empty() ? "empty" : vilrt::fuzz::to_string(vilrt::fuzz::SensorReader(uint8_t(s[0]) % uint8_t(vilrt::fuzz::SensorReader::kCount)));
      (r == vilrt::fuzz::FuzzOutcome::Accepted ? stats[name].first : stats[name].second)++;
    } catch (const std::exception& e) {
      std::ofstream("sensor-sweep-crash.bin", std::ios::binary) << s;
      std::fprintf(stderr, "sensor_sweep: input %ld: non-vilrt exception: %s (written to sensor-sweep-crash.bin)\n", i, e.what());
      return 1;
    }
  }
  for (const auto& [name, c] : stats) std::printf("%-16s %8ld accepted %8ld refused\n", name.c_str(), c.first, c.second);
  std::printf("sensor_sweep: %ld inputs, no crash\n", count);
  return 0;
}
