# python/: the `vilrt` Python module (package python/vilrt + extension vilrt._vilrt) for Debian's
# /usr/bin/python3, on Debian's pybind11-dev. Built when pybind11 and the embedding API are present;
# lands in build/python/vilrt/ (PYTHONPATH=build/python), installed into the interpreter's
# site-packages under the install prefix.
if(NOT TARGET vilrt_api OR NOT TARGET vilrt_onnx)
  message(STATUS "vilrt: Python module skipped (needs the embedding API and the ONNX frontend)")
  return()
endif()
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Interpreter the vilrt Python module is built for")
find_package(Python3 COMPONENTS Interpreter Development QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "vilrt: Python module skipped (needs ${Python3_EXECUTABLE} with its headers and pybind11-dev)")
  return()
endif()
message(STATUS "vilrt: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

set(VILRT_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "Build-tree PYTHONPATH of the vilrt module")
pybind11_add_module(vilrt_python MODULE src/module.cpp src/errors.cpp src/engine.cpp src/pipeline.cpp src/encoders.cpp)
set_target_properties(vilrt_python PROPERTIES OUTPUT_NAME _vilrt
  LIBRARY_OUTPUT_DIRECTORY ${VILRT_PYTHON_DIR}/vilrt)
target_link_libraries(vilrt_python PRIVATE vilrt_api vilrt_compiler vilrt_onnx vilrt_plan vilrt_runtime)
target_compile_options(vilrt_python PRIVATE -Wall -Wextra)

# The pure-Python files of the package, copied beside the extension.
set(_py_files __init__.py __init__.pyi py.typed)
foreach(f ${_py_files})
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/vilrt/${f} ${VILRT_PYTHON_DIR}/vilrt/${f} COPYONLY)
endforeach()

# cmake --install: <prefix>/lib/python3.X/dist-packages/vilrt (on sys.path of Debian's /usr/bin/python3
# for the prefix /usr/local), the interpreter's purelib path relative to its prefix elsewhere.
execute_process(COMMAND ${Python3_EXECUTABLE} -c
  "import sysconfig; print(sysconfig.get_path('purelib', vars={'base': '', 'platbase': ''}).lstrip('/'))"
  OUTPUT_VARIABLE _py_site OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX REPLACE "^local/" "" _py_site "${_py_site}")  # Debian's posix_local scheme adds local/ itself
set(VILRT_PYTHON_INSTALL_DIR "${_py_site}" CACHE STRING "Install destination of the vilrt package (relative to the prefix)")
install(TARGETS vilrt_python LIBRARY DESTINATION ${VILRT_PYTHON_INSTALL_DIR}/vilrt COMPONENT python)
foreach(f ${_py_files})
  install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/vilrt/${f} DESTINATION ${VILRT_PYTHON_INSTALL_DIR}/vilrt COMPONENT python)
endforeach()

if(VILRT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
