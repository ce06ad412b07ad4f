// Regression replay of the sensor fuzz corpus (tests/pipeline/fuzz/corpus, seeded by make_seeds.py
// from the real frames and grown by fuzz_sensors): every file is accepted or refused with a
// vilrt::Error — no crash, no other exception type. Files named crash-* / leak-* / oom-* /
// timeout-* are inputs that once failed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "fuzz/sensor_fuzz.h"

namespace fs = std::filesystem;

TEST(sensor_fuzz_corpus, EveryFileIsAcceptedOrRefusedCleanly) {
  const fs::path dir = fs::path(VILRT_SOURCE_DIR) / "tests" / "pipeline" / "fuzz" / "corpus";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  std::map<std::string, std::pair<int, int>> per_reader;  // accepted, refused
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ++files;
    try {
      const auto out = vilrt::fuzz::fuzz_sensor_input(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
      if (bytes.empty()) continue;
      auto& c = per_reader[vilrt::fuzz::to_string(vilrt::fuzz::SensorReader(uint8_t(bytes[0]) % uint8_t(vilrt::fuzz::SensorReader::kCount)))];
      (out == vilrt::fuzz::FuzzOutcome::Accepted ? c.first : c.second)++;
    } catch (const std::exception& x) {
      ADD_FAILURE() << e.path() << ": non-vilrt exception: " << x.what();
    }
  }
  for (const auto& [r, c] : per_reader) std::printf("%-16s %d accepted, %d refused\n", r.c_str(), c.first, c.second);
  EXPECT_GE(files, 10u);
  // the real-file seeds of every reader are accepted
  for (const char* r : {"velodyne", "kitti-calib", "orfd-calib", "kitti-depth-png", "orfd-depth-png", "eval-dataset"})
    EXPECT_GT(per_reader[r].first, 0) << r << ": no corpus file accepted";
}
