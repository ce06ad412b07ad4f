# runtime/core: Engine, ExecutionContext, the Backend interface and the explicit backend table.
# vilrt_runtime_api: headers only (what a backend library implements against).
# vilrt_runtime: the engine + the table, linking every backend built (cpu always, vulkan if present).
add_library(vilrt_runtime_api INTERFACE)
target_include_directories(vilrt_runtime_api INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_runtime_api INTERFACE vilrt_plan vilrt_ir)

add_library(vilrt_runtime STATIC src/engine.cpp src/context.cpp src/registry.cpp src/fallback.cpp)
target_link_libraries(vilrt_runtime PUBLIC vilrt_runtime_api
  PRIVATE vilrt_cpu spdlog::spdlog vilrt_xxhash)
# The backend table gets the Vulkan backend when runtime/vulkan is in the build (added before this
# folder, runtime/CMakeLists.txt); the installed export then names the real target.
if(TARGET vilrt_vulkan)
  target_link_libraries(vilrt_runtime PRIVATE vilrt_vulkan)
  target_compile_definitions(vilrt_runtime PRIVATE VILRT_HAVE_VULKAN=1)
endif()
target_compile_options(vilrt_runtime PRIVATE -Wall -Wextra)
