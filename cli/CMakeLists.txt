# cli/: the `vilrt` command (build/bin/vilrt).
add_executable(vilrt src/main.cpp src/model_io.cpp src/cmd_inspect.cpp src/cmd_run.cpp src/cmd_bench.cpp)
target_link_libraries(vilrt PRIVATE vilrt_ir vilrt_reference vilrt_plan vilrt_plan_exec
  vilrt_runtime vilrt_harness CLI11::CLI11 fmt::fmt)
# export-litevilnet / import / compile, and bench of a model rather than a plan: the compiler and
# model builder, absent from the lean runtime (VILRT_RUNTIME_ONLY).
if(TARGET vilrt_compiler AND TARGET vilrt_models)
  target_sources(vilrt PRIVATE src/cmd_export.cpp src/cmd_import.cpp src/cmd_compile.cpp)
  target_link_libraries(vilrt PRIVATE vilrt_models vilrt_compiler)
  target_compile_definitions(vilrt PRIVATE VILRT_HAVE_COMPILER=1)
endif()
target_compile_definitions(vilrt PRIVATE VILRT_VERSION="${PROJECT_VERSION}")
target_compile_options(vilrt PRIVATE -Wall -Wextra)
if(TARGET vilrt_onnx)
  target_link_libraries(vilrt PRIVATE vilrt_onnx)
  target_compile_definitions(vilrt PRIVATE VILRT_HAVE_ONNX=1)
endif()
# segment / eval: the embedding API (api/), when built.
if(TARGET vilrt_api)
  target_sources(vilrt PRIVATE src/cmd_segment.cpp src/cmd_eval.cpp)
  target_link_libraries(vilrt PRIVATE vilrt_api)
  target_compile_definitions(vilrt PRIVATE VILRT_HAVE_API=1)
endif()
# bench: the latency harness (runtime/harness); --end-to-end frames default to the shared data.
target_compile_definitions(vilrt PRIVATE VILRT_DEFAULT_DATA_DIR="${VILRT_DATA_DIR}")
