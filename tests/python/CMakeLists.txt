# The PyTorch reference model and its exports (Debian's /usr/bin/python3 with python3-torch).
find_program(VILRT_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME python.unittest
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1
          ${VILRT_PYTHON} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR} -t ${CMAKE_CURRENT_SOURCE_DIR} -v
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(python.unittest PROPERTIES TIMEOUT 900 LABELS python)
