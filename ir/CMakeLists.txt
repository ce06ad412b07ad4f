# ir/: the graph IR — schema, in-memory graph, verification, serialization, statistics.
vilrt_flatbuffers_schema(vilrt_ir_schema ${CMAKE_CURRENT_SOURCE_DIR}/schema/vgraph.fbs)

add_library(vilrt_ir STATIC
  src/tensor.cpp src/attr.cpp src/op_table.cpp src/op_defaults.cpp src/graph.cpp src/serialize.cpp src/stats.cpp)
target_include_directories(vilrt_ir PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_ir PUBLIC fmt::fmt PRIVATE $<BUILD_INTERFACE:vilrt_ir_schema>)
target_compile_options(vilrt_ir PRIVATE -Wall -Wextra)

# The GLSL header of the op table's activation / element-wise codes (ACT_*, EW_*), generated at build
# time from ops.def; shaders/ adds VILRT_GLSL_CODES_DIR to glslang's include path.
add_executable(vilrt_glsl_codes tools/glsl_codes.cpp)
target_include_directories(vilrt_glsl_codes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vilrt_glsl_codes PRIVATE fmt::fmt)
set(VILRT_GLSL_CODES_DIR ${CMAKE_BINARY_DIR}/generated/glsl CACHE INTERNAL "")
set(VILRT_GLSL_CODES ${VILRT_GLSL_CODES_DIR}/vilrt_op_codes.glsl CACHE INTERNAL "")
add_custom_command(OUTPUT ${VILRT_GLSL_CODES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VILRT_GLSL_CODES_DIR}
  COMMAND vilrt_glsl_codes ${VILRT_GLSL_CODES}
  DEPENDS vilrt_glsl_codes ${CMAKE_CURRENT_SOURCE_DIR}/include/vilrt/ir/ops.def
  COMMENT "op codes -> vilrt_op_codes.glsl" VERBATIM)
add_custom_target(vilrt_glsl_codes_header DEPENDS ${VILRT_GLSL_CODES})
