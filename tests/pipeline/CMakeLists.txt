vilrt_add_gtest(vilrt_pipeline_tests
  SOURCES
    test_calib_lidar.cpp
    test_adi.cpp
    test_depth3_image.cpp
    test_postprocess_path.cpp
    test_metrics.cpp
    test_bad_input.cpp
  LIBS vilrt_pipeline)
