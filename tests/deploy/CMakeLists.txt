# tests/deploy: the deployment suite on a LiteViLNet 96x320 plan compiled by the host build.
# Full (host) build: fixtures compile the plans into build/testdata/deploy and record the host CPU's
# outputs (DeployHost.WriteHostOutputs). Lean build (VILRT_RUNTIME_ONLY, the aarch64 cross build):
# VILRT_DEPLOY_PLAN_DIR names that folder; the tests run under CMAKE_CROSSCOMPILING_EMULATOR, and
# examples/robot_app runs on the real frames of VILRT_DATA_DIR.
if(VILRT_RUNTIME_ONLY)
  set(VILRT_DEPLOY_PLAN_DIR "${CMAKE_SOURCE_DIR}/build/testdata/deploy" CACHE PATH
    "Plans compiled by the host build (lv96x320.plan, lv96x320_fp16.plan, *.host.f32)")
  set(_dir ${VILRT_DEPLOY_PLAN_DIR})
else()
  set(_dir ${CMAKE_BINARY_DIR}/testdata/deploy)
  file(MAKE_DIRECTORY ${_dir})
  add_test(NAME deploy.plan_export COMMAND $<TARGET_FILE:vilrt> export-litevilnet --height 96 --width 320 --no-aux
    -o ${_dir}/lv96x320.vgraph)
  add_test(NAME deploy.plan_fp32 COMMAND $<TARGET_FILE:vilrt> compile ${_dir}/lv96x320.vgraph -o ${_dir}/lv96x320.plan)
  add_test(NAME deploy.plan_fp16 COMMAND $<TARGET_FILE:vilrt> compile ${_dir}/lv96x320.vgraph --fp16
    -o ${_dir}/lv96x320_fp16.plan)
  set_tests_properties(deploy.plan_export PROPERTIES FIXTURES_SETUP deploy_graph)
  set_tests_properties(deploy.plan_fp32 deploy.plan_fp16 PROPERTIES FIXTURES_REQUIRED deploy_graph FIXTURES_SETUP deploy_plans)
endif()

add_executable(test_deploy test_deploy.cpp)
target_link_libraries(test_deploy PRIVATE vilrt_runtime vilrt_cpu vilrt_plan vilrt_plan_exec GTest::gtest GTest::gtest_main)
target_compile_definitions(test_deploy PRIVATE VILRT_DEPLOY_PLAN_DIR="${_dir}")
if(NOT VILRT_RUNTIME_ONLY)
  target_compile_definitions(test_deploy PRIVATE VILRT_DEPLOY_WRITE_OUTPUTS=1)
endif()
set_target_properties(test_deploy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# One ctest entry per suite (discovery would run the emulator at build time).
foreach(s DeployPlanLoader DeployPlan DeployCpu DeployHost)
  add_test(NAME deploy.${s} COMMAND test_deploy --gtest_filter=${s}.*)
  set_tests_properties(deploy.${s} PROPERTIES LABELS deploy TIMEOUT 900)
  if(NOT VILRT_RUNTIME_ONLY)
    set_tests_properties(deploy.${s} PROPERTIES FIXTURES_REQUIRED deploy_plans)
  endif()
endforeach()
if(NOT VILRT_RUNTIME_ONLY)
  set_tests_properties(deploy.DeployHost PROPERTIES FIXTURES_SETUP deploy_host_outputs)
endif()

# The embedding API example on the real frames (ORFD depth sequence, KITTI LiDAR scans).
if(VILRT_RUNTIME_ONLY AND TARGET robot_app AND EXISTS ${VILRT_DATA_DIR}/orfd)
  add_test(NAME deploy.robot_app_orfd COMMAND robot_app --plan ${_dir}/lv96x320.plan --threads 2 --backend cpu
    --sequence ${VILRT_DATA_DIR}/orfd/y0613_1242 --layout orfd)
  add_test(NAME deploy.robot_app_kitti COMMAND robot_app --plan ${_dir}/lv96x320.plan --threads 2 --backend cpu
    --sequence ${VILRT_DATA_DIR}/kitti_object --layout kitti)
  set_tests_properties(deploy.robot_app_orfd deploy.robot_app_kitti PROPERTIES LABELS deploy TIMEOUT 900)
endif()
