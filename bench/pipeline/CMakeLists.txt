find_package(benchmark REQUIRED)
add_executable(bench_pipeline_adi bench_adi.cpp)
target_link_libraries(bench_pipeline_adi PRIVATE vilrt_pipeline benchmark::benchmark)
target_compile_definitions(bench_pipeline_adi PRIVATE VILRT_DATA_DIR="${VILRT_DATA_DIR}")
