# vilrt — graph compiler and runtime for LiteViLNet.
# Data flow, one folder per stage:
#   model file -> ir/ (graph) -> compiler/ (passes, plan) -> runtime/ (cpu | vulkan) -> outputs
cmake_minimum_required(VERSION 3.25)
project(vilrt VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(VILRT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VILRT_BUILD_BENCH "Build benchmarks" ON)
# The lean runtime (what a robot needs, as TensorRT's lean runtime): ir, plan/, runtime/, shaders/,
# pipeline/, api/ and a CLI that runs, benches, inspects and segments plans. No ONNX, protobuf,
# compiler passes, model builder, benchmarks or Python; tests are the deployment suite (tests/deploy).
option(VILRT_RUNTIME_ONLY "Build only the lean runtime (no compiler, ONNX, models, bench, Python)" OFF)
if(VILRT_RUNTIME_ONLY)
  set(VILRT_BUILD_BENCH OFF CACHE BOOL "Build benchmarks" FORCE)
endif()

# Sanitizers (docs/reliability.md): "address" (or ON) = ASan + UBSan, every finding fatal
# (-fno-sanitize-recover=all); "thread" = TSan. scripts/test.sh --sanitize / --tsan use them.
set(VILRT_SANITIZE "OFF" CACHE STRING "Sanitizer build: OFF, address (ASan + UBSan; ON is the same) or thread (TSan)")
string(TOLOWER "${VILRT_SANITIZE}" _vilrt_san)
if(_vilrt_san STREQUAL "address" OR _vilrt_san STREQUAL "on")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  set(VILRT_SANITIZE_LINK_OPTIONS -fsanitize=address,undefined -fno-sanitize-recover=all)
elseif(_vilrt_san STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  set(VILRT_SANITIZE_LINK_OPTIONS -fsanitize=thread)
elseif(NOT _vilrt_san STREQUAL "off" AND NOT _vilrt_san STREQUAL "")
  message(FATAL_ERROR "VILRT_SANITIZE='${VILRT_SANITIZE}': expected OFF, address or thread")
endif()
if(VILRT_SANITIZE_LINK_OPTIONS)
  add_link_options(${VILRT_SANITIZE_LINK_OPTIONS})  # cmake/VilrtInstall.cmake exports them too
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(VilrtDeps)
include(VilrtHelpers)

# Shared data (real KITTI/ORFD frames) lives beside the checkout.
get_filename_component(VILRT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)
set(VILRT_DATA_DIR "${VILRT_SHARED_DIR}/data" CACHE PATH "Real sample frames (KITTI, ORFD)")

if(VILRT_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

# Order follows the data flow: model file -> ir/ graph -> compiler/ passes -> plan/ file ->
# runtime/ (reference | cpu | vulkan, with shaders/) -> outputs; pipeline/ (sensor pre- and
# postprocessing) and api/ (the embedding API) sit on the runtime; cli/ is the one command.
# plan/ is the contract between compiler and runtime: both link it, neither sees the other.
vilrt_add_stage(ir)
if(NOT VILRT_RUNTIME_ONLY)
  vilrt_add_stage(compiler)  # onnx frontend, passes, plan writer
elseif(VILRT_BUILD_TESTS)
  # The lean build's tests only: the CPU kernel harness (tests/cpu/test_kernels.cpp) compiles
  # one-node plans. Neither the runtime libraries nor the CLI link it; nothing of it is installed.
  add_subdirectory(compiler/passes)
endif()
vilrt_add_stage(plan)        # plan format: schema, Plan, verifying reader
vilrt_add_stage(shaders)     # GLSL -> SPIR-V, embedded
vilrt_add_stage(runtime)     # reference executor, cpu, vulkan, engine, latency harness
if(NOT VILRT_RUNTIME_ONLY)
  vilrt_add_stage(models)
endif()
vilrt_add_stage(pipeline)    # sensor preprocessing and postprocessing
vilrt_add_stage(api)         # embedding API (vilrt/vilrt.h)
vilrt_add_stage(cli)
if(NOT VILRT_RUNTIME_ONLY)
  vilrt_add_stage(python)    # the `vilrt` Python module (pybind11; needs the ONNX frontend)
endif()
if(VILRT_BUILD_BENCH)
  vilrt_add_stage(bench)
endif()
if(VILRT_BUILD_TESTS AND VILRT_RUNTIME_ONLY)
  add_subdirectory(tests/deploy)  # the deployment suite alone: plans come from a host build
elseif(VILRT_BUILD_TESTS)
  vilrt_add_stage(tests)
endif()
vilrt_add_stage(examples)
include(VilrtInstall)
