# bench/soak: a long run of one context (N inferences of LiteViLNet), sampling RSS, open file
# descriptors and latency percentiles over time; prints the RSS slope and the p99 drift. Not a
# test: run it and quote the figures (docs/reliability.md).
if(TARGET vilrt_models AND TARGET vilrt_compiler)
  add_executable(bench_soak soak.cpp)
  target_link_libraries(bench_soak PRIVATE vilrt_runtime vilrt_compiler vilrt_models CLI11::CLI11 fmt::fmt)
  if(TARGET vilrt_vulkan)
    target_link_libraries(bench_soak PRIVATE vilrt_vulkan)
  endif()
endif()
