# tests/common: fixtures shared by test suites (no tests of their own).
if(TARGET vilrt_models AND TARGET vilrt_reference)
  add_library(vilrt_test_litevilnet STATIC litevilnet_fixture.cpp)
  target_include_directories(vilrt_test_litevilnet PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(vilrt_test_litevilnet PUBLIC vilrt_models vilrt_reference)
endif()
