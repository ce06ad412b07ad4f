# bench/cpu: Google Benchmark microbenchmarks of the CPU kernels on LiteViLNet's shapes. The
# `vilrt bench` harness itself is runtime/harness (vilrt_harness), used by the CLI.
find_package(benchmark REQUIRED)
add_executable(bench_cpu_kernels src/bench_kernels.cpp)
target_link_libraries(bench_cpu_kernels PRIVATE vilrt_runtime vilrt_compiler benchmark::benchmark)
