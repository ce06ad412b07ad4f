# cmake --install: the embedding API (vilrt::vilrt) with the static libraries it needs, their public
# headers, and a CMake package so that an application does
#   find_package(vilrt REQUIRED)
#   target_link_libraries(app PRIVATE vilrt::vilrt)
# Included once, at the end of the top-level CMakeLists.txt (every target exists by then).
# Layout under the prefix: include/vilrt/..., lib/libvilrt_*.a, lib/cmake/vilrt/, bin/vilrt.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(NOT TARGET vilrt_api)
  message(STATUS "vilrt: install rules skipped (the embedding API, api/, is not in this build)")
  return()
endif()

# Libraries of the API, in dependency order; each is exported as vilrt::<name without vilrt_>.
set(_vilrt_install_targets vilrt_xxhash vilrt_ir vilrt_plan vilrt_reference vilrt_plan_exec vilrt_runtime_api
    vilrt_cpu)
if(TARGET vilrt_vulkan)
  list(APPEND _vilrt_install_targets vilrt_shaders vilrt_vulkan)
endif()
list(APPEND _vilrt_install_targets vilrt_runtime vilrt_pipeline vilrt_api)
foreach(t ${_vilrt_install_targets})
  if(NOT TARGET ${t})
    message(FATAL_ERROR "vilrt install: target ${t} is missing (a stage it lives in was skipped?)")
  endif()
  string(REGEX REPLACE "^vilrt_" "" _export_name ${t})
  set_target_properties(${t} PROPERTIES EXPORT_NAME ${_export_name})
endforeach()
set_target_properties(vilrt_api PROPERTIES EXPORT_NAME vilrt)  # vilrt::vilrt, as the in-tree alias

# vilrt_pipeline gives its include directories as source paths only; give them an install form.
get_target_property(_pipeline_inc vilrt_pipeline INTERFACE_INCLUDE_DIRECTORIES)
if(NOT "${_pipeline_inc}" MATCHES "INSTALL_INTERFACE")
  set(_inc "")
  foreach(d ${_pipeline_inc})
    list(APPEND _inc "$<BUILD_INTERFACE:${d}>")
  endforeach()
  list(APPEND _inc "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
  set_property(TARGET vilrt_pipeline PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
endif()

# A sanitizer build's static libraries call into the sanitizer runtime: an application linking the
# installed package needs the same link flags, so the exported vilrt::vilrt carries them.
foreach(f ${VILRT_SANITIZE_LINK_OPTIONS})
  target_link_options(vilrt_api INTERFACE "$<INSTALL_INTERFACE:${f}>")
endforeach()

install(TARGETS ${_vilrt_install_targets} EXPORT vilrtTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET vilrt)
  install(TARGETS vilrt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# Public headers: those the installed libraries' headers include.
set(_inc_dst ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/ir/include/vilrt DESTINATION ${_inc_dst} FILES_MATCHING PATTERN "*.h" PATTERN "*.def")
install(FILES ${CMAKE_SOURCE_DIR}/shaders/include/vilrt/shaders/interface.def DESTINATION ${_inc_dst}/vilrt/shaders)
foreach(d plan runtime/core runtime/cpu runtime/reference runtime/plan_exec pipeline api)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${d}/include/vilrt DESTINATION ${_inc_dst} FILES_MATCHING PATTERN "*.h")
endforeach()
if(TARGET vilrt_vulkan)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/runtime/vulkan/include/vilrt ${CMAKE_SOURCE_DIR}/shaders/include/vilrt
          DESTINATION ${_inc_dst} FILES_MATCHING PATTERN "*.h")
endif()

set(VILRT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vilrt)
install(EXPORT vilrtTargets NAMESPACE vilrt:: DESTINATION ${VILRT_CMAKE_DIR})
set(VILRT_WITH_VULKAN OFF)
if(TARGET vilrt_vulkan)
  set(VILRT_WITH_VULKAN ON)
endif()
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/vilrtConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cmake/vilrtConfig.cmake INSTALL_DESTINATION ${VILRT_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/vilrtConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/vilrtConfig.cmake ${CMAKE_BINARY_DIR}/cmake/vilrtConfigVersion.cmake
  DESTINATION ${VILRT_CMAKE_DIR})
