# tests/zoo: the equivalence zoo (models/python/zoo) through `vilrt compile` and `vilrt run` on the CPU
# and Vulkan engines. The exports are written at test time into the build dir by fixture tests
# (Debian's /usr/bin/python3 with torch + onnx); check_zoo.py then compiles and runs each one.
# Whole networks at 384x1248 take minutes: labelled slow.
if(NOT TARGET vilrt_onnx OR NOT TARGET vilrt)
  return()
endif()
find_program(VILRT_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
set(_zoo_py ${CMAKE_SOURCE_DIR}/models/python/zoo/export_zoo.py)
set(_zoo_check ${CMAKE_CURRENT_SOURCE_DIR}/check_zoo.py)
set(_zoo_dir ${CMAKE_BINARY_DIR}/testdata/zoo)
set(_backends cpu)
if(TARGET vilrt_vulkan)
  list(APPEND _backends vulkan)
endif()

# name: fixture / test stem; args: export_zoo.py arguments; kind: block | network; labels
# The export arguments may end with CHECK_ARGS ... (check_zoo.py options, e.g. --fp16).
function(vilrt_zoo_suite name kind labels timeout)
  cmake_parse_arguments(Z "" "" "CHECK_ARGS" ${ARGN})
  set(dir ${_zoo_dir}/${name})
  add_test(NAME zoo.export.${name}
    COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1 ${VILRT_PYTHON} ${_zoo_py} --out ${dir} ${Z_UNPARSED_ARGUMENTS})
  set_tests_properties(zoo.export.${name} PROPERTIES FIXTURES_SETUP zoo_${name} TIMEOUT ${timeout} LABELS "zoo;${labels}")
  foreach(b ${_backends})
    add_test(NAME zoo.${name}.${b}
      COMMAND ${VILRT_PYTHON} ${_zoo_check} --vilrt $<TARGET_FILE:vilrt> --zoo ${dir} --backend ${b} --kind ${kind}
              --table ${dir}/table.${b}.md ${Z_CHECK_ARGS})
    set_tests_properties(zoo.${name}.${b} PROPERTIES FIXTURES_REQUIRED zoo_${name} TIMEOUT ${timeout}
      LABELS "zoo;${labels}" SKIP_RETURN_CODE 77)
  endforeach()
endfunction()

vilrt_zoo_suite(blocks block "" 900 --blocks --height 96 --width 320)
# whole networks also as FP16 plans: the same road decision (logit > 0) on >= 99.9 % of pixels
vilrt_zoo_suite(networks_96x320 network "" 1500 --networks --height 96 --width 320 CHECK_ARGS --fp16)
vilrt_zoo_suite(networks_384x1248 network "slow" 3600 --networks --height 384 --width 1248 --configs 17 CHECK_ARGS --fp16)
