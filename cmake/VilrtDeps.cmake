# All dependencies are Debian 12 packages installed by scripts/setup.sh. Nothing is downloaded.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
if(NOT OpenCV_FOUND)
  # Debian's per-module packages (libopencv-{core,imgproc,imgcodecs}-dev) without the libopencv-dev
  # meta-package, which alone ships OpenCVConfig.cmake (the usual case for an arm64 cross build).
  find_path(VILRT_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  foreach(m core imgproc imgcodecs)
    find_library(VILRT_OPENCV_${m} opencv_${m} REQUIRED)
    add_library(opencv_${m} SHARED IMPORTED)
    set_target_properties(opencv_${m} PROPERTIES IMPORTED_LOCATION ${VILRT_OPENCV_${m}}
      INTERFACE_INCLUDE_DIRECTORIES ${VILRT_OPENCV_INCLUDE_DIR})
  endforeach()
  message(STATUS "vilrt: OpenCV modules without a CMake package: ${VILRT_OPENCV_core}")
endif()
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
if(VILRT_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
find_program(FLATC flatc REQUIRED)
find_path(FLATBUFFERS_INCLUDE_DIR flatbuffers/flatbuffers.h REQUIRED)
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY xxhash REQUIRED)
add_library(vilrt_xxhash INTERFACE)
target_include_directories(vilrt_xxhash INTERFACE ${XXHASH_INCLUDE_DIR})
target_link_libraries(vilrt_xxhash INTERFACE ${XXHASH_LIBRARY})

# flatbuffers_schema(TARGET name SCHEMA file.fbs) -> generated header dir on an INTERFACE target.
function(vilrt_flatbuffers_schema target schema)
  get_filename_component(base ${schema} NAME_WE)
  set(outdir ${CMAKE_CURRENT_BINARY_DIR}/generated)
  set(out ${outdir}/${base}_generated.h)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${outdir}
    COMMAND ${FLATC} --cpp --scoped-enums -o ${outdir} ${schema}
    DEPENDS ${schema}
    COMMENT "flatc ${base}.fbs")
  add_custom_target(${target}_gen DEPENDS ${out})
  add_library(${target} INTERFACE)
  add_dependencies(${target} ${target}_gen)
  target_include_directories(${target} INTERFACE ${outdir} ${FLATBUFFERS_INCLUDE_DIR})
endfunction()
