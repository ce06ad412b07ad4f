# tests/runtime: Engine / ExecutionContext — lifecycle, zero-copy I/O, two threads, error cases,
# backend selection and fallback, plan files, profiling.
if(TARGET vilrt_models AND TARGET vilrt_compiler)
  vilrt_add_gtest(test_runtime_engine SOURCES test_engine.cpp LIBS vilrt_runtime vilrt_compiler vilrt_models vilrt_plan)
endif()
if(TARGET vilrt_vulkan AND TARGET test_runtime_engine)
  target_link_libraries(test_runtime_engine PRIVATE vilrt_vulkan)
  target_compile_definitions(test_runtime_engine PRIVATE VILRT_TEST_HAVE_VULKAN=1)
endif()
# the unfused global-query attention (generic kernels only) under FallbackPolicy::Strict, CPU and Vulkan
if(TARGET vilrt_compiler)
  vilrt_add_gtest(test_runtime_attention SOURCES test_unfused_attention.cpp
    LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference vilrt_plan fmt::fmt)
  if(TARGET vilrt_vulkan)
    target_link_libraries(test_runtime_attention PRIVATE vilrt_vulkan)
    target_compile_definitions(test_runtime_attention PRIVATE VILRT_TEST_HAVE_VULKAN=1)
  endif()
endif()
# the CPU backend's thread pool alone under stress (tests/deploy builds it too, for qemu-aarch64)
if(TARGET vilrt_cpu)
  vilrt_add_gtest(test_thread_pool SOURCES test_thread_pool.cpp LIBS vilrt_cpu)
endif()
