# runtime/vulkan: the Vulkan backend — device layer (loader, capabilities, allocator, pipeline cache,
# pipelines), command recording, kernel-family encoders over the embedded shaders (shaders/), and
# plan execution with per-kernel CPU fallback. The Vulkan loader is opened at run time (dlopen), so
# nothing here links libvulkan; only the headers are needed to build.
find_path(VULKAN_HEADERS_DIR vulkan/vulkan.h REQUIRED)
add_library(vilrt_vulkan STATIC
  src/loader.cpp src/capabilities.cpp src/allocator.cpp src/pipeline_cache.cpp src/pipelines.cpp
  src/device.cpp src/dispatch.cpp src/program.cpp src/kernel_table.cpp
  src/kernels_conv.cpp src/kernels_texel.cpp src/weight_pack.cpp src/kernels_eltwise.cpp src/kernels_reduce.cpp src/kernels_matmul.cpp src/backend.cpp)
target_include_directories(vilrt_vulkan PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include> ${VULKAN_HEADERS_DIR})
target_link_libraries(vilrt_vulkan PUBLIC vilrt_runtime_api vilrt_plan vilrt_ir vilrt_shaders fmt::fmt
  PRIVATE vilrt_xxhash ${CMAKE_DL_LIBS} Threads::Threads)
target_compile_options(vilrt_vulkan PRIVATE -Wall -Wextra)

