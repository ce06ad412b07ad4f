# tests/reliability: NaN visibility across backends, concurrency (several contexts and engines),
# faults (pipeline cache, unwritable outputs). docs/reliability.md.
if(TARGET vilrt_models AND TARGET vilrt_compiler AND TARGET vilrt_plan_exec)
  set(_rel_libs vilrt_runtime vilrt_cpu vilrt_compiler vilrt_plan_exec vilrt_reference vilrt_models)
  if(TARGET vilrt_vulkan)
    list(APPEND _rel_libs vilrt_vulkan)
  endif()
  vilrt_add_gtest(test_reliability_nan SOURCES test_nan.cpp LIBS ${_rel_libs})
endif()
if(TARGET vilrt_api)
  vilrt_add_gtest(test_reliability_sanity SOURCES test_sanity.cpp LIBS vilrt_api vilrt_pipeline fmt::fmt)
endif()

# The command line refusing nonsense (the plan and fixtures of tests/cli).
if(TARGET vilrt AND TARGET vilrt_api)
  set(_cli ${CMAKE_BINARY_DIR}/testdata/cli)
  set(_ko ${VILRT_DATA_DIR}/kitti_object)
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/testdata/reliability)
  file(WRITE ${CMAKE_BINARY_DIR}/testdata/reliability/empty.plan "")
  add_test(NAME reliability.inspect_empty_plan COMMAND vilrt inspect ${CMAKE_BINARY_DIR}/testdata/reliability/empty.plan)
  set_tests_properties(reliability.inspect_empty_plan PROPERTIES
    PASS_REGULAR_EXPRESSION "empty\\.plan': truncated: the plan file is empty \\(0 bytes\\)" FAIL_REGULAR_EXPRESSION "ONNX")
  foreach(speed inf nan -1 1e9)
    add_test(NAME reliability.segment_speed_${speed} COMMAND vilrt segment --plan ${_cli}/lv64.plan
      --rgb ${_ko}/image_2/000000.png --lidar ${_ko}/velodyne/000000.bin --calib ${_ko}/calib/000000.txt
      --speed ${speed} -o ${CMAKE_BINARY_DIR}/testdata/reliability/seg_speed)
    set_tests_properties(reliability.segment_speed_${speed} PROPERTIES FIXTURES_REQUIRED "cli_model;cli_plan"
      PASS_REGULAR_EXPRESSION "--speed [^ ]+ m/s is out of range \\(expected a finite value in \\[0, 20\\]\\)|--speed: .*(not|could not|failed)")
  endforeach()
endif()
if(TARGET vilrt_models AND TARGET vilrt_compiler)
  set(_conc_libs vilrt_runtime vilrt_cpu vilrt_compiler vilrt_models Threads::Threads)
  if(TARGET vilrt_vulkan)
    list(APPEND _conc_libs vilrt_vulkan)
  endif()
  vilrt_add_gtest(test_reliability_concurrency SOURCES test_concurrency.cpp LIBS ${_conc_libs})
  if(_vilrt_san STREQUAL "thread")  # scripts/test.sh --tsan: fewer runs, the same threads
    target_compile_definitions(test_reliability_concurrency PRIVATE VILRT_CPU_RUNS=20 VILRT_VK_RUNS=4)
  endif()
  # the full 4 x 200 on Vulkan (minutes on lavapipe): ctest -L slow
  vilrt_add_gtest(test_reliability_concurrency_slow SOURCES test_concurrency.cpp LIBS ${_conc_libs} PROPERTIES LABELS slow)
  target_compile_definitions(test_reliability_concurrency_slow PRIVATE VILRT_VK_RUNS=200)
endif()
# vilrt bench --contexts N: N contexts of one engine on N threads, outputs checked bitwise.
if(TARGET vilrt)
  add_test(NAME reliability.bench_contexts_cpu COMMAND vilrt bench ${CMAKE_BINARY_DIR}/testdata/cli/lv64.plan --backend cpu
    --contexts 4 --threads 1 --warmup 2 --iterations 25 --repeats 1 --no-peak)
  add_test(NAME reliability.bench_contexts_vulkan COMMAND vilrt bench ${CMAKE_BINARY_DIR}/testdata/cli/lv64.plan --backend vulkan
    --contexts 2 --threads 1 --warmup 1 --iterations 5 --repeats 1 --no-peak)
  set_tests_properties(reliability.bench_contexts_cpu reliability.bench_contexts_vulkan PROPERTIES
    FIXTURES_REQUIRED "cli_model;cli_plan" TIMEOUT 300
    PASS_REGULAR_EXPRESSION "aggregate [0-9.]+ FPS .*context 0 +latency ms: median .*outputs bit-identical across [24] contexts")
endif()
if(TARGET vilrt_models AND TARGET vilrt_compiler AND TARGET vilrt_vulkan)
  vilrt_add_gtest(test_reliability_faults SOURCES test_faults.cpp LIBS vilrt_runtime vilrt_vulkan vilrt_compiler vilrt_models fmt::fmt)
  # injected allocation / submission failures, the memory budget on Vulkan
  vilrt_add_gtest(test_reliability_device_faults SOURCES test_device_faults.cpp LIBS vilrt_runtime vilrt_vulkan vilrt_compiler vilrt_models)
endif()
if(TARGET vilrt AND TARGET vilrt_api)
  add_test(NAME reliability.output_faults COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/output_faults.sh $<TARGET_FILE:vilrt>
    ${CMAKE_BINARY_DIR}/testdata/cli/lv64.plan ${VILRT_DATA_DIR}/kitti_object ${CMAKE_BINARY_DIR}/testdata/reliability/out_faults)
  set_tests_properties(reliability.output_faults PROPERTIES FIXTURES_REQUIRED "cli_model;cli_plan"
    PASS_REGULAR_EXPRESSION "output faults: all passed" TIMEOUT 300)
endif()
