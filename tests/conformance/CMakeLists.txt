# tests/conformance: the one conformance harness. One table of kernel cases (case_table.h: odd
# channel counts, the large sizes beyond the device limits, attributes, every epilogue) compiled by
# the real compiler and run on every backend (reference plan executor, the CPU at every ISA level,
# Vulkan in every variant and layout, texels on and off) against the reference executor, asserting
# what ran. The large cases marked slow run in the *_slow executables (label slow).
add_library(vilrt_conformance STATIC case_table.cpp cases_conv.cpp cases_ops.cpp cases_large.cpp harness.cpp)
target_link_libraries(vilrt_conformance PUBLIC vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference vilrt_plan vilrt_plan_exec
  fmt::fmt GTest::gtest)
set(_conf_libs vilrt_conformance)
vilrt_add_gtest(test_conformance_cpu SOURCES test_cpu.cpp LIBS ${_conf_libs})
vilrt_add_gtest(test_conformance_cpu_slow SOURCES test_cpu.cpp LIBS ${_conf_libs} PROPERTIES LABELS slow)
target_compile_definitions(test_conformance_cpu_slow PRIVATE VILRT_CONFORMANCE_SLOW=1)
# The Vulkan part runs as a few gtest shards, not one process per case: each process opens the
# device with the validation layer and compiles its pipelines (about half a second of CPU on
# lavapipe), which one-process-per-case would pay 130 times. Failures name the case in the output.
function(vilrt_conformance_vulkan name shards labels)
  add_executable(${name} test_vulkan.cpp)
  target_link_libraries(${name} PRIVATE vilrt_conformance vilrt_vulkan GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  math(EXPR _last "${shards} - 1")
  foreach(i RANGE ${_last})
    add_test(NAME ${name}.shard${i} COMMAND ${name})
    set_tests_properties(${name}.shard${i} PROPERTIES TIMEOUT 1200 LABELS "${labels}"
      ENVIRONMENT "GTEST_TOTAL_SHARDS=${shards};GTEST_SHARD_INDEX=${i}")
  endforeach()
endfunction()
if(TARGET vilrt_vulkan)
  vilrt_conformance_vulkan(test_conformance_vulkan 8 "vulkan")
  vilrt_conformance_vulkan(test_conformance_vulkan_slow 4 "vulkan;slow")
  target_compile_definitions(test_conformance_vulkan_slow PRIVATE VILRT_CONFORMANCE_SLOW=1)
endif()
