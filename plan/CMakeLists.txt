# plan/: the plan file format — the contract between the compiler (writer) and every runtime that
# executes plans (reader). Schema, in-memory Plan (vilrt/plan/plan.h), kernel kinds, FP16
# conversion, writer, verifying reader, describe. Depends on vilrt_ir only; never on compiler/.
vilrt_flatbuffers_schema(vilrt_plan_schema ${CMAKE_CURRENT_SOURCE_DIR}/schema/plan.fbs)

add_library(vilrt_plan STATIC src/kernel_kind.cpp src/plan.cpp src/verify.cpp src/plan_io.cpp src/describe.cpp)
# plan.h takes its spec-constant ids from the shader interface list (shaders/include/vilrt/shaders/
# interface.def, a header-only file: no link dependency on the shaders).
target_include_directories(vilrt_plan PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/shaders/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_plan PUBLIC vilrt_ir PRIVATE $<BUILD_INTERFACE:vilrt_plan_schema> vilrt_xxhash)
target_compile_options(vilrt_plan PRIVATE -Wall -Wextra)
