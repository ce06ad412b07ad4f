# tests/plan: plan::verify (every refusal names kernel / binding and field; accepted plans run) and
# the plan fuzz harness: the corpus replay runs in the suite; the libFuzzer target is opt-in.
add_library(vilrt_plan_fuzz STATIC fuzz/plan_fuzz.cpp)
target_link_libraries(vilrt_plan_fuzz PUBLIC vilrt_runtime vilrt_plan vilrt_ir)

set(_plan_test_libs vilrt_plan_fuzz vilrt_compiler vilrt_plan vilrt_plan_exec vilrt_reference vilrt_runtime vilrt_ir)
vilrt_add_gtest(test_plan_verify SOURCES test_plan_verify.cpp LIBS ${_plan_test_libs})
vilrt_add_gtest(test_plan_fuzz_corpus SOURCES test_plan_fuzz_corpus.cpp LIBS vilrt_plan_fuzz vilrt_ir)

# Seed corpus writer (by hand: make_plan_fuzz_seeds tests/plan/fuzz/corpus).
add_executable(make_plan_fuzz_seeds fuzz/make_seeds.cpp)
target_link_libraries(make_plan_fuzz_seeds PRIVATE vilrt_compiler vilrt_plan vilrt_plan_exec vilrt_reference vilrt_ir GTest::gtest)

# libFuzzer target (clang only), in its own build dir:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DVILRT_FUZZ=ON -DVILRT_SKIP_STAGES="vulkan;bench;examples"
#     -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=all"
#   cmake --build build-fuzz --target fuzz_plan_load; see docs/plan-format.md ("Fuzzing").
option(VILRT_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(VILRT_FUZZ)
  add_executable(fuzz_plan_load fuzz/fuzz_plan_load.cpp)
  target_link_libraries(fuzz_plan_load PRIVATE vilrt_plan_fuzz)
  target_compile_options(fuzz_plan_load PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_plan_load PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

# Single-bit-flip + reseal mutants for tests/plan/bitflip_reseal.sh (not part of the suite).
add_executable(plan_bitflip fuzz/bitflip.cpp)
target_link_libraries(plan_bitflip PRIVATE vilrt_plan vilrt_ir)
set_target_properties(plan_bitflip PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# libFuzzer-free stress run of the same entry point (gcc builds): plan_mutate_sweep CORPUS SEED COUNT.
add_executable(plan_mutate_sweep fuzz/mutate_sweep.cpp)
target_link_libraries(plan_mutate_sweep PRIVATE vilrt_plan_fuzz vilrt_ir)
set_target_properties(plan_mutate_sweep PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
