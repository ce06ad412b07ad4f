// Shared helpers of the pipeline tests.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <string>

#include <gtest/gtest.h>

#include "vilrt/error.h"

namespace vilrt::pipeline::test {

inline std::filesystem::path data(const std::string& rel) { return std::filesystem::path(VILRT_DATA_DIR) / rel; }

// A fresh scratch directory under the build tree.
inline std::filesystem::path scratch(const std::string& name) {
  auto d = std::filesystem::path(VILRT_BINARY_DIR) / "tests" / "pipeline_scratch" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline void write_bytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream o(p, std::ios::binary);
  o << bytes;
}

// Expects fn to throw vilrt::Error of `cat` whose message contains every string in `parts`.
inline void expect_error(const std::function<void()>& fn, ErrorCategory cat, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "expected vilrt::Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), cat) << e.what();
    for (const auto& s : parts) EXPECT_NE(e.message().find(s), std::string::npos) << "'" << s << "' not in: " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception type: " << e.what();
  }
}

}  // namespace vilrt::pipeline::test
