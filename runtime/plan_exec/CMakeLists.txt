# runtime/plan_exec: a plain executor over a compiled plan — the plan's kernel list run with the
# reference kernels, every binding read from / written to the arena exactly as the plan lays it out
# (offsets, strides, NC4HW4, FP16 storage). It checks plans, not speed. Links vilrt_plan from
# plan/ (the plan format library; it depends on vilrt_ir only).
add_library(vilrt_plan_exec STATIC src/plan_executor.cpp)
target_include_directories(vilrt_plan_exec PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_plan_exec PUBLIC vilrt_plan vilrt_reference)
target_compile_options(vilrt_plan_exec PRIVATE -Wall -Wextra)
