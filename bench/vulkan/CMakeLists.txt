# bench/vulkan: LiteViLNet on the Vulkan backend (cold/warm start, latency, per-kernel profile).
if(TARGET vilrt_models AND TARGET vilrt_compiler AND TARGET vilrt_runtime)
  add_executable(bench_vulkan bench_vulkan.cpp)
  target_link_libraries(bench_vulkan PRIVATE vilrt_runtime vilrt_vulkan vilrt_compiler vilrt_models vilrt_reference)
endif()
if(TARGET vilrt_compiler AND TARGET vilrt_runtime)
  add_executable(bench_vulkan_kernels bench_kernels.cpp)
  target_link_libraries(bench_vulkan_kernels PRIVATE vilrt_runtime vilrt_vulkan vilrt_compiler)
endif()
