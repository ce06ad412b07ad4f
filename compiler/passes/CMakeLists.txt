# compiler/passes: the graph passes, lowering to a plan, memory planning, compile() — vilrt_compiler.
add_library(vilrt_compiler STATIC
  src/graph_util.cpp src/pass_manager.cpp src/cleanup.cpp src/canonicalize.cpp src/bn_fold.cpp src/equivalent_forms.cpp
  src/block_fusion.cpp src/operand_order.cpp src/epilogue_fusion.cpp src/memory_plan.cpp src/lower.cpp src/lower_emit.cpp src/compile.cpp)
target_include_directories(vilrt_compiler PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_compiler PUBLIC vilrt_plan vilrt_ir PRIVATE vilrt_reference vilrt_xxhash)
target_compile_options(vilrt_compiler PRIVATE -Wall -Wextra)
