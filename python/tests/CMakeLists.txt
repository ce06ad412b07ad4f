# python/tests: the pytest suite of the vilrt Python module, against the CLI (build/bin/vilrt) and the
# real frames of the shared data. One ctest, python.api.
add_test(NAME python.api
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(python.api PROPERTIES TIMEOUT 300 LABELS python
  ENVIRONMENT "PYTHONPATH=${VILRT_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1;VILRT_CLI=$<TARGET_FILE:vilrt>;VILRT_DATA_DIR=${VILRT_DATA_DIR};VILRT_TEST_WORK=${CMAKE_BINARY_DIR}/testdata/python;VILRT_SOURCE_DIR=${CMAKE_SOURCE_DIR};VILRT_BUILD_DIR=${CMAKE_BINARY_DIR};VILRT_CMAKE=${CMAKE_COMMAND}")
add_dependencies(vilrt_python vilrt)
