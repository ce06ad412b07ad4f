# ctest robot.install_and_app: cmake --install BUILD_DIR into WORK/prefix, configure and build
# examples/robot_app alone against it (find_package(vilrt)), run it on real frame sequences.
# Args: BUILD_DIR SOURCE_DIR WORK DATA_DIR PLAN GENERATOR.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(STEP_OUT "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
step("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK}/prefix)
foreach(f include/vilrt/vilrt.h include/vilrt/api/pipeline.h include/vilrt/runtime/engine.h include/vilrt/pipeline/adi.h
          lib/cmake/vilrt/vilrtConfig.cmake lib/cmake/vilrt/vilrtTargets.cmake lib/libvilrt_api.a)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "install: ${f} missing under ${WORK}/prefix")
  endif()
endforeach()
# The app sees only the prefix: no source or build tree on its include or package paths.
step("configure robot_app" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/robot_app -B ${WORK}/app -G ${GENERATOR}
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)
step("build robot_app" ${CMAKE_COMMAND} --build ${WORK}/app)
file(STRINGS ${WORK}/app/CMakeCache.txt vilrt_dir REGEX "^vilrt_DIR:")
if(NOT vilrt_dir MATCHES "${WORK}/prefix")
  message(FATAL_ERROR "robot_app found vilrt elsewhere: ${vilrt_dir}")
endif()

step("robot_app orfd" ${WORK}/app/robot_app --plan ${PLAN} --sequence ${DATA_DIR}/orfd/y0613_1242 --layout orfd
  --camera-height 1.2 --out ${WORK}/out_orfd)
message("${STEP_OUT}")
string(REGEX MATCHALL "\n1623721[0-9]+ +depth3 road" frames "${STEP_OUT}")
list(LENGTH frames n)
if(NOT n EQUAL 6 OR NOT STEP_OUT MATCHES "latency over 5 frame")
  message(FATAL_ERROR "robot_app on ORFD: expected 6 depth3 frames and a summary, got ${n}")
endif()
if(NOT EXISTS ${WORK}/out_orfd/1623721492790/overlay.png)
  message(FATAL_ERROR "robot_app on ORFD: no overlay written")
endif()

step("robot_app kitti" ${WORK}/app/robot_app --plan ${PLAN} --sequence ${DATA_DIR}/kitti_object --layout kitti)
message("${STEP_OUT}")
if(NOT STEP_OUT MATCHES "000000 +adi road" OR NOT STEP_OUT MATCHES "000001 +adi road .*cmd ")
  message(FATAL_ERROR "robot_app on the KITTI scans: expected two ADI frames")
endif()
