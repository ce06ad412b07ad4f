# ir/: the graph IR — schema, in-memory graph, verification, serialization, statistics.
vilrt_flatbuffers_schema(vilrt_ir_schema ${CMAKE_CURRENT_SOURCE_DIR}/schema/vgraph.fbs)

add_library(vilrt_ir STATIC
  src/tensor.cpp src/attr.cpp src/op_table.cpp src/graph.cpp src/serialize.cpp src/stats.cpp)
target_include_directories(vilrt_ir PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_ir PUBLIC fmt::fmt PRIVATE $<BUILD_INTERFACE:vilrt_ir_schema>)
target_compile_options(vilrt_ir PRIVATE -Wall -Wextra)
