// Internal helpers of vilrt_pipeline (not installed): file access and a tiny parallel-for.
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "vilrt/error.h"

namespace vilrt::pipeline::detail {

inline std::string path_str(const std::filesystem::path& p) { return p.string(); }

// Throws Io when the path does not name a readable regular file.
inline void require_file(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(ErrorCategory::Io, "{} '{}': file does not exist", what, path_str(path));
  if (!std::filesystem::is_regular_file(path, ec)) fail(ErrorCategory::Io, "{} '{}': not a regular file", what, path_str(path));
}

inline std::string read_text_file(const std::filesystem::path& path, const char* what) {
  require_file(path, what);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ErrorCategory::Io, "{} '{}': cannot open for reading", what, path_str(path));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(ErrorCategory::Io, "{} '{}': read error", what, path_str(path));
  return s;
}

// cv::imread with the checks every reader needs.
inline cv::Mat imread_checked(const std::filesystem::path& path, int flags, const char* what) {
  require_file(path, what);
  cv::Mat m;
  try {
    m = cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    fail(ErrorCategory::Io, "{} '{}': cannot decode image ({})", what, path_str(path), e.what());
  }
  if (m.empty()) fail(ErrorCategory::Io, "{} '{}': not a decodable image (corrupt or unsupported format)", what, path_str(path));
  return m;
}

inline int resolve_threads(int n) {
  if (n > 0) return n;
  unsigned h = std::thread::hardware_concurrency();
  return h == 0 ? 1 : static_cast<int>(h);
}

// Runs f(begin, end) over [0, n) split into `threads` contiguous chunks; the caller runs one.
template <typename F>
void parallel_ranges(int n, int threads, F&& f) {
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) {
    f(0, n);
    return;
  }
  std::vector<std::jthread> pool;
  pool.reserve(threads - 1);
  auto chunk = [&](int t) { return static_cast<int>(static_cast<long long>(n) * t / threads); };
  for (int t = 1; t < threads; ++t) pool.emplace_back([&, t] { f(chunk(t), chunk(t + 1)); });
  f(0, chunk(1));
}

// Like parallel_ranges, but the chunk borders are chosen so that every chunk carries about the
// same total of cost[i] (cost.size() == n items).
template <typename F>
void parallel_weighted(const std::vector<double>& cost, int threads, F&& f) {
  const int n = static_cast<int>(cost.size());
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) {
    f(0, n);
    return;
  }
  double total = 0;
  for (double c : cost) total += c;
  std::vector<int> border(threads + 1, n);
  border[0] = 0;
  double acc = 0;
  int t = 1;
  for (int i = 0; i < n && t < threads; ++i) {
    acc += cost[i];
    while (t < threads && acc >= total * t / threads) border[t++] = i + 1;
  }
  std::vector<std::jthread> pool;
  pool.reserve(threads - 1);
  for (int k = 1; k < threads; ++k) pool.emplace_back([&, k] { f(border[k], border[k + 1]); });
  f(border[0], border[1]);
}

}  // namespace vilrt::pipeline::detail
