# vilrt_pipeline: model-independent sensor preprocessing (LiDAR -> ADI, depth -> depth3, RGB),
# postprocessing (probabilities, masks, images, centre path, pure pursuit) and metrics.
add_library(vilrt_pipeline STATIC
  src/calib.cpp
  src/lidar.cpp
  src/adi.cpp
  src/depth3.cpp
  src/image.cpp
  src/postprocess.cpp
  src/path.cpp
  src/ground_truth.cpp
  src/metrics.cpp
)
target_include_directories(vilrt_pipeline PUBLIC include ${CMAKE_SOURCE_DIR}/ir/include)
target_link_libraries(vilrt_pipeline PUBLIC
  opencv_core opencv_imgproc opencv_imgcodecs Eigen3::Eigen fmt::fmt
  nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(vilrt_pipeline PRIVATE -Wall -Wextra)
