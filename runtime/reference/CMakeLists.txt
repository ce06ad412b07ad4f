# runtime/reference: naive FP32 kernels (the numerical truth) and the graph executor built on them.
add_library(vilrt_reference STATIC src/kernels.cpp src/executor.cpp)
target_include_directories(vilrt_reference PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_reference PUBLIC vilrt_ir)
target_compile_options(vilrt_reference PRIVATE -Wall -Wextra)
