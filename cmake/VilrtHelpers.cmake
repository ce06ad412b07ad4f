# Adds a top-level stage directory when it has a CMakeLists.txt.
# VILRT_SKIP_STAGES (a ;-list) leaves stages out, e.g. while one is mid-edit.
set(VILRT_SKIP_STAGES "" CACHE STRING "Top-level stages to leave out of the build")
function(vilrt_add_stage dir)
  if(dir IN_LIST VILRT_SKIP_STAGES)
    message(STATUS "vilrt: stage '${dir}' skipped (VILRT_SKIP_STAGES)")
    return()
  endif()
  if(EXISTS ${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endfunction()

# Adds every immediate subdirectory of the current source dir that has a CMakeLists.txt.
function(vilrt_add_subdirs)
  file(GLOB children RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child ${children})
    if(child IN_LIST VILRT_SKIP_STAGES)
      continue()
    endif()
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()

# vilrt_add_gtest(NAME SOURCES src... LIBS lib... [PROPERTIES prop value ...])
# One GoogleTest executable, discovered by ctest. Tests find real data via VILRT_DATA_DIR
# and the repository via VILRT_SOURCE_DIR (compile definitions, not environment variables).
function(vilrt_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VILRT_DATA_DIR="${VILRT_DATA_DIR}"
    VILRT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    VILRT_BINARY_DIR="${CMAKE_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${T_PROPERTIES})
endfunction()
