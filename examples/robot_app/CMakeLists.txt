# robot_app: a robot's perception loop on the vilrt embedding API — a sequence of frames through one
# Pipeline, one drive command per frame, latency summary at the end.
# Standalone, against an installed vilrt:
#   cmake -S examples/robot_app -B build-app -DCMAKE_PREFIX_PATH=<install prefix> && cmake --build build-app
# In the vilrt tree it builds against the vilrt::vilrt target directly.
cmake_minimum_required(VERSION 3.25)
project(vilrt_robot_app LANGUAGES CXX)

if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release)
  endif()
  find_package(vilrt 0.1 REQUIRED)
endif()

add_executable(robot_app main.cpp)
target_link_libraries(robot_app PRIVATE vilrt::vilrt)
