# runtime/: everything that executes plans, in dependency order: the reference kernels (the
# numerical truth) and the plain plan executor, the CPU and Vulkan backends, the engine that owns
# them (core), and the latency harness behind `vilrt bench` (harness).
add_subdirectory(reference)
add_subdirectory(plan_exec)
add_subdirectory(cpu)
if(NOT "vulkan" IN_LIST VILRT_SKIP_STAGES)
  add_subdirectory(vulkan)
endif()
add_subdirectory(core)
add_subdirectory(harness)
