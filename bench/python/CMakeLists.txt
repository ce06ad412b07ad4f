# bench/python: the Python call overhead of vilrt.Context.run() over the C++ ExecutionContext::run()
# on the same plan (run.sh runs both and prints the difference of the medians).
add_executable(bench_python_run_cpp run_cpp.cpp)
target_link_libraries(bench_python_run_cpp PRIVATE vilrt_runtime fmt::fmt)
