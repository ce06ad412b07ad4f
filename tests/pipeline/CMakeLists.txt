vilrt_add_gtest(vilrt_pipeline_tests
  SOURCES
    test_calib_lidar.cpp
    test_adi.cpp
    test_depth3_image.cpp
    test_postprocess_path.cpp
    test_metrics.cpp
    test_bad_input.cpp
  LIBS vilrt_pipeline)

# The sensor-reader fuzz harness (fuzz/sensor_fuzz.h): the corpus replay runs in the suite; the
# libFuzzer target is opt-in (VILRT_FUZZ=ON with clang; docs/reliability.md).
if(TARGET vilrt_api)
  add_library(vilrt_sensor_fuzz STATIC fuzz/sensor_fuzz.cpp)
  target_link_libraries(vilrt_sensor_fuzz PUBLIC vilrt_api vilrt_pipeline)
  vilrt_add_gtest(test_sensor_fuzz_corpus SOURCES test_sensor_fuzz_corpus.cpp LIBS vilrt_sensor_fuzz)
  # libFuzzer-free stress run of the same entry point (gcc builds): sensor_sweep CORPUS SEED COUNT.
  add_executable(sensor_sweep fuzz/sensor_sweep.cpp)
  target_link_libraries(sensor_sweep PRIVATE vilrt_sensor_fuzz)
  set_target_properties(sensor_sweep PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  if(VILRT_FUZZ)
    add_executable(fuzz_sensors fuzz/fuzz_sensors.cpp)
    target_link_libraries(fuzz_sensors PRIVATE vilrt_sensor_fuzz)
    target_compile_options(fuzz_sensors PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_sensors PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endif()
