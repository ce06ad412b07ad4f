# compiler/plan: the plan file format — schema, in-memory Plan, writer, verifying reader, describe.
# Used by the compiler (writer) and by every runtime that executes plans (reader), so it depends on
# vilrt_ir only.
vilrt_flatbuffers_schema(vilrt_plan_schema ${CMAKE_CURRENT_SOURCE_DIR}/schema/plan.fbs)

add_library(vilrt_plan STATIC src/kernel_kind.cpp src/plan.cpp src/verify.cpp src/plan_io.cpp src/describe.cpp)
target_include_directories(vilrt_plan PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_plan PUBLIC vilrt_ir PRIVATE $<BUILD_INTERFACE:vilrt_plan_schema> vilrt_xxhash)
target_compile_options(vilrt_plan PRIVATE -Wall -Wextra)
