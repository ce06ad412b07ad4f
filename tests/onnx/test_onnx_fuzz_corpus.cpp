// Regression test of the fuzz corpus (tests/onnx/fuzz/corpus, grown by fuzz_onnx_import): every
// file either imports to a verified graph or fails with a vilrt::Error — no crash, no other
// exception type. Files named crash-* / leak-* / timeout-* are inputs that once failed.
#include <gtest/gtest.h>

#include <filesystem>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/onnx/importer.h"

namespace fs = std::filesystem;

TEST(onnx_fuzz_corpus, EveryFileImportsOrFailsCleanly) {
  const fs::path dir = fs::path(VILRT_SOURCE_DIR) / "tests" / "onnx" / "fuzz" / "corpus";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  size_t files = 0, imported = 0, errors = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    ++files;
    const auto bytes = vilrt::ir::read_file_bytes(e.path());
    vilrt::onnx::ImportOptions o;
    o.external_data_dir = "/nonexistent-vilrt-fuzz";
    try {
      const auto g = vilrt::onnx::import_onnx_bytes(bytes, e.path().filename().string(), o);
      EXPECT_FALSE(g.outputs.empty()) << e.path();
      ++imported;
    } catch (const vilrt::Error& err) {
      EXPECT_FALSE(err.message().empty()) << e.path();
      ++errors;
    } catch (const std::exception& x) {
      ADD_FAILURE() << e.path() << ": non-vilrt exception: " << x.what();
    }
  }
  std::printf("corpus: %zu files, %zu imported, %zu rejected with vilrt::Error\n", files, imported, errors);
  EXPECT_GT(files, 10u);
  EXPECT_GT(imported, 0u);
  EXPECT_GT(errors, 0u);
}
