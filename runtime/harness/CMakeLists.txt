# runtime/harness: the latency harness behind `vilrt bench` (library vilrt_harness): the paper's
# model-only FPS protocol over a compiled plan — measure.cpp (engine, repeats, profile, outputs),
# report.cpp (the printed report), json.cpp (--export-json, --trace), peak.cpp (FMA peak), contexts.cpp
# (--contexts N: N contexts of one engine on N threads, outputs checked bitwise). It takes
# plans only, so it needs no compiler. The ISA-specific peak loops are built for their architecture alone.
add_library(vilrt_harness STATIC src/measure.cpp src/report.cpp src/json.cpp src/peak.cpp src/contexts.cpp)
target_include_directories(vilrt_harness PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_harness PUBLIC vilrt_runtime vilrt_plan PRIVATE vilrt_cpu
  nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
target_compile_options(vilrt_harness PRIVATE -Wall -Wextra)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(vilrt_harness PRIVATE src/peak_avx512.cpp src/peak_avx2.cpp)
  # The independent peak check `vilrt bench --peak` prints beside measure_fma_peak: its source is
  # bench/'s (written apart from the harness loop, in inline assembly), compiled in here.
  target_sources(vilrt_harness PRIVATE ${PROJECT_SOURCE_DIR}/bench/cpu/fma_peak.cpp)
  target_include_directories(vilrt_harness PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/bench/cpu/include>)
  target_compile_definitions(vilrt_harness PUBLIC VILRT_HAVE_FMA_CHECK=1)
  set_source_files_properties(src/peak_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mfma")
  set_source_files_properties(src/peak_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  target_sources(vilrt_harness PRIVATE src/peak_neon.cpp)
endif()
