# tests/robot: the embedding API (Pipeline, engines, eval driver), `vilrt segment` / `vilrt eval`, and
# the installed package (cmake --install + find_package(vilrt) + examples/robot_app on real frames).
if(NOT TARGET vilrt_api)
  return()
endif()
set(RT ${CMAKE_BINARY_DIR}/testdata/robot)
set(RPLANS ${RT}/plans)
file(MAKE_DIRECTORY ${RPLANS})

# Fixture: the built-in LiteViLNet at 96 x 320 compiled to FP32 and FP16 plans.
add_test(NAME robot.plan_export COMMAND $<TARGET_FILE:vilrt> export-litevilnet --height 96 --width 320 --no-aux
  -o ${RPLANS}/lv96x320.vgraph)
add_test(NAME robot.plan_fp32 COMMAND $<TARGET_FILE:vilrt> compile ${RPLANS}/lv96x320.vgraph -o ${RPLANS}/lv96x320.plan)
add_test(NAME robot.plan_fp16 COMMAND $<TARGET_FILE:vilrt> compile ${RPLANS}/lv96x320.vgraph --fp16
  -o ${RPLANS}/lv96x320_fp16.plan)
set_tests_properties(robot.plan_export PROPERTIES FIXTURES_SETUP robot_graph)
set_tests_properties(robot.plan_fp32 robot.plan_fp16 PROPERTIES FIXTURES_REQUIRED robot_graph FIXTURES_SETUP robot_plans)

vilrt_add_gtest(test_robot_api SOURCES test_robot_api.cpp
  LIBS vilrt_api vilrt_models vilrt_compiler)
vilrt_add_gtest(test_calibrate SOURCES test_calibrate.cpp
  LIBS vilrt_api vilrt_models vilrt_compiler vilrt_cpu)
vilrt_add_gtest(test_robot_cli SOURCES test_robot_cli.cpp LIBS vilrt_pipeline
  PROPERTIES FIXTURES_REQUIRED robot_plans)
add_dependencies(test_robot_cli vilrt)

# Install into a temporary prefix, build examples/robot_app against it with find_package(vilrt),
# run it on the ORFD sequence (depth) and the KITTI scans (LiDAR).
add_test(NAME robot.install_and_app COMMAND ${CMAKE_COMMAND}
  -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DWORK=${RT}/install
  -DDATA_DIR=${VILRT_DATA_DIR} -DPLAN=${RPLANS}/lv96x320.plan -DGENERATOR=${CMAKE_GENERATOR}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/install_and_run.cmake)
set_tests_properties(robot.install_and_app PROPERTIES FIXTURES_REQUIRED robot_plans TIMEOUT 600 LABELS install)
