# api/: the embedding API for robot applications — public headers vilrt/vilrt.h (umbrella) and
# vilrt/api/{pipeline,frame_io,latency,eval,calibrate}.h. One Pipeline runs preprocess (pipeline/) -> model
# (runtime/core Engine) -> postprocess on a frame.
# Target vilrt_api, also vilrt::vilrt (in this build and, after `cmake --install`, from
# find_package(vilrt); see cmake/VilrtInstall.cmake).
add_library(vilrt_api STATIC
  src/engine_load.cpp src/pipeline.cpp src/preprocess.cpp src/frame_io.cpp src/latency.cpp src/eval.cpp src/calibrate.cpp)
add_library(vilrt::vilrt ALIAS vilrt_api)
target_include_directories(vilrt_api PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_api PUBLIC vilrt_runtime vilrt_pipeline vilrt_plan vilrt_ir
  opencv_core opencv_imgproc opencv_imgcodecs Eigen3::Eigen fmt::fmt)
target_link_libraries(vilrt_api PRIVATE vilrt_cpu)  # calibrate.cpp: which convs the CPU runs on BF16
target_compile_options(vilrt_api PRIVATE -Wall -Wextra)
target_compile_definitions(vilrt_api PRIVATE VILRT_VERSION="${PROJECT_VERSION}")
