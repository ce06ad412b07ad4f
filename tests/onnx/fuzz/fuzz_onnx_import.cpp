// libFuzzer target: arbitrary bytes through the ONNX importer. Any outcome other than a graph or a
// vilrt::Error (a crash, a sanitizer report, another exception type) is a bug.
// Build and run: see docs/onnx.md ("Fuzzing").
#include <cstddef>
#include <cstdint>

#include "vilrt/error.h"
#include "vilrt/onnx/importer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    vilrt::onnx::ImportOptions o;
    o.external_data_dir = "/nonexistent-vilrt-fuzz";  // never read real files
    const auto g = vilrt::onnx::import_onnx_bytes({data, size}, "fuzz", o);
    (void)g;
  } catch (const vilrt::Error&) {
  }
  return 0;
}
