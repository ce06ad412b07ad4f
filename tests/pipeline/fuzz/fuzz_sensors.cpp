// libFuzzer target: the sensor readers (velodyne .bin, KITTI and ORFD calib, KITTI and ORFD depth
// PNGs, vilrt eval's dataset layout) through one entry point (sensor_fuzz.h). Any outcome other
// than acceptance or a vilrt::Error (a crash, a sanitizer report, another exception) is a bug.
// Build and run: docs/reliability.md ("Fuzzing").
#include "sensor_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)vilrt::fuzz::fuzz_sensor_input(data, size);
  return 0;
}
