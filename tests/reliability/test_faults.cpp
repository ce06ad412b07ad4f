// Faults a robot meets, on the Vulkan pipeline cache: a truncated, corrupted or foreign cache file
// is a miss (or a rejection with a note), never a crash, and the engine's outputs are bit-identical
// to an engine without a cache; the file is replaced atomically (no temp files left, a concurrent
// writer never leaves a damaged file); an unwritable cache directory leaves the engine running with
// a note. Each case uses a device of its own (VulkanOptions::descriptor_sets differs), because a
// device seeds its cache from the file once.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "small_plan.h"
#include "vilrt/error.h"

namespace vilrt {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / fmt::format("vilrt_reliab_{}_{}", name, ::getpid());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A Vulkan engine on its own device (`device_tag` picks it), or nullptr without a Vulkan device.
std::shared_ptr<const rt::Engine> vk_engine(const fs::path& cache_dir, uint32_t device_tag) {
  rt::EngineOptions eo;
  eo.backend = "vulkan";
  eo.threads = 1;
  eo.fallback = rt::FallbackPolicy::Strict;
  eo.vulkan.pipeline_cache_dir = cache_dir;
  eo.vulkan.descriptor_sets = 4100 + device_tag;
  eo.log_config = false;
  try {
    return rt::Engine::create(reltest::small_plan(), eo);
  } catch (const Error& e) {
    if (e.category() == ErrorCategory::Device) return nullptr;
    throw;
  }
}

std::string read(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(i), std::istreambuf_iterator<char>()};
}
void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

size_t temp_files_in(const fs::path& dir) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().string().find(".tmp") != std::string::npos ? 1 : 0;
  return n;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(PipelineCacheFaults, DamagedOrForeignFilesAreAMissNeverACrash) {
  const auto none = vk_engine("-", 0);
  if (!none) GTEST_SKIP() << "no Vulkan device";
  const auto want = reltest::run_once(*none);
  const auto dir = fresh_dir("pcache_damage");
  std::string good;
  fs::path file;
  {
    const auto e = vk_engine(dir, 1);
    file = e->prepare_stats().at(0).cache_file;
    ASSERT_TRUE(fs::exists(file)) << file;
    good = read(file);
    ASSERT_GE(good.size(), 32u);  // the header (lavapipe's cache is the header alone)
    EXPECT_EQ(temp_files_in(dir), 0u) << "a temp file left next to the cache";
  }
  struct Case { const char* what; std::string bytes; };
  std::string flipped = good, foreign = good, body = good;
  flipped[16] = char(flipped[16] ^ 0xFF);        // pipelineCacheUUID
  foreign[8] = char(foreign[8] ^ 0x5A);          // vendorID: another driver's cache
  // the driver's payload damaged (or, where the driver writes none, a garbage payload after a valid header)
  if (body.size() <= 40) body += std::string(512, '\x5A');
  for (size_t i = 40; i < body.size(); i += 7) body[i] = char(body[i] ^ 0xA5);
  std::string bad_size = good;
  bad_size[0] = char(0xFF);                      // header length larger than the file
  const Case cases[] = {
      {"empty", ""},
      {"shorter than the header", good.substr(0, 20)},
      {"truncated", good.substr(0, good.size() / 2)},
      {"truncated in the payload", body.substr(0, 40 + (body.size() - 40) / 2)},
      {"another pipelineCacheUUID", flipped},
      {"another driver's header", foreign},
      {"corrupted payload", body},
      {"header length past the end", bad_size},
      {"garbage", std::string(4096, 'x')},
  };
  uint32_t tag = 2;
  for (const auto& c : cases) {
    write(file, c.bytes);
    const auto e = vk_engine(dir, tag++);
    ASSERT_TRUE(e) << c.what;
    const auto& st = e->prepare_stats().at(0);
    EXPECT_TRUE(st.pipeline_cache == "rejected" || st.pipeline_cache == "miss" || st.pipeline_cache == "hit")
        << c.what << ": " << st.pipeline_cache;
    if (st.pipeline_cache == "rejected") EXPECT_NE(st.cache_note.find(file.string()), std::string::npos) << c.what << ": " << st.cache_note;
    EXPECT_TRUE(same_bits(reltest::run_once(*e), want)) << c.what << ": outputs differ from an engine without a cache";
    // the damaged file was replaced by a valid one
    const auto again = vk_engine(dir, tag++);
    EXPECT_EQ(again->prepare_stats().at(0).pipeline_cache, "hit") << c.what;
    EXPECT_EQ(temp_files_in(dir), 0u) << c.what;
  }
  fs::remove_all(dir);
}

TEST(PipelineCacheFaults, UnwritableDirectoryLeavesTheEngineRunningWithANote) {
  const auto none = vk_engine("-", 0);
  if (!none) GTEST_SKIP() << "no Vulkan device";
  const auto want = reltest::run_once(*none);
  // a directory below a regular file can be neither created nor written (even by root)
  const auto dir = fresh_dir("pcache_ro");
  write(dir / "file", "x");
  const auto e = vk_engine(dir / "file" / "cache", 40);
  ASSERT_TRUE(e);
  const auto& st = e->prepare_stats().at(0);
  EXPECT_NE(st.cache_note.find("cannot write"), std::string::npos) << st.cache_note;
  EXPECT_NE(e->describe().find("pipeline cache note"), std::string::npos) << e->describe();
  EXPECT_TRUE(same_bits(reltest::run_once(*e), want));
  fs::remove_all(dir);
}

TEST(PipelineCacheFaults, TwoWritersAtOnceLeaveAValidFile) {
  const auto none = vk_engine("-", 0);
  if (!none) GTEST_SKIP() << "no Vulkan device";
  const auto dir = fresh_dir("pcache_two");
  // two devices of this process compile and save the same cache file at the same time
  std::shared_ptr<const rt::Engine> a, b;
  std::thread ta([&] { a = vk_engine(dir, 50); });
  b = vk_engine(dir, 51);
  ta.join();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(temp_files_in(dir), 0u);
  const auto c = vk_engine(dir, 52);
  EXPECT_EQ(c->prepare_stats().at(0).pipeline_cache, "hit");
  EXPECT_TRUE(same_bits(reltest::run_once(*c), reltest::run_once(*none)));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vilrt
