# bench/cpu: the `vilrt bench` logic (vilrt_bench: run_bench, format_results, results_json, FMA
# peak), the standalone vilrt-bench tool, and Google Benchmark microbenchmarks of the CPU kernels.
add_library(vilrt_bench STATIC src/bench.cpp src/peak_avx512.cpp src/peak_avx2.cpp)
target_include_directories(vilrt_bench PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vilrt_bench PUBLIC vilrt_runtime PRIVATE vilrt_cpu vilrt_compiler vilrt_models vilrt_onnx vilrt_plan
  nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
target_compile_options(vilrt_bench PRIVATE -Wall -Wextra)
set_source_files_properties(src/peak_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mfma")
set_source_files_properties(src/peak_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")

add_executable(vilrt-bench src/main.cpp)
target_link_libraries(vilrt-bench PRIVATE vilrt_bench CLI11::CLI11 fmt::fmt)

find_package(benchmark REQUIRED)
add_executable(bench_cpu_kernels src/bench_kernels.cpp)
target_link_libraries(bench_cpu_kernels PRIVATE vilrt_runtime vilrt_compiler benchmark::benchmark)
