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
target_link_libraries(test_deploy PRIVATE vilrt_runtime vilrt_cpu vilrt_plan vilrt_plan_exec vilrt_ir GTest::gtest GTest::gtest_main)
# CPU threads of the engines under test: two, as natively, so the emulated runs go through the
# thread pool's handoffs too.
set(VILRT_DEPLOY_THREADS 2 CACHE STRING "CPU threads of the deployment tests' engines")
target_compile_definitions(test_deploy PRIVATE VILRT_DEPLOY_PLAN_DIR="${_dir}" VILRT_DEPLOY_THREADS=${VILRT_DEPLOY_THREADS})
if(NOT VILRT_RUNTIME_ONLY)
  target_compile_definitions(test_deploy PRIVATE VILRT_DEPLOY_WRITE_OUTPUTS=1)
endif()
set_target_properties(test_deploy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# One ctest entry per suite or plan (discovery would run the emulator at build time).
if(VILRT_RUNTIME_ONLY)
  set(_suites DeployPlanLoader DeployPlan DeployGraph DeployCpu.Fp32Plan DeployCpu.Fp16Plan)
else()
  set(_suites DeployPlanLoader DeployPlan DeployGraph DeployHost)
endif()
foreach(s ${_suites})
  string(REPLACE "." "_" _n ${s})
  if(s MATCHES "\\.")
    set(_f ${s})
  else()
    set(_f ${s}.*)
  endif()
  add_test(NAME deploy.${_n} COMMAND test_deploy --gtest_filter=${_f})
  set_tests_properties(deploy.${_n} PROPERTIES LABELS deploy TIMEOUT 900)
  if(NOT VILRT_RUNTIME_ONLY)
    set_tests_properties(deploy.${_n} PROPERTIES FIXTURES_REQUIRED deploy_plans)
  endif()
endforeach()

# The CPU part of the conformance harness (tests/conformance: every case of the kernel table
# against the reference executor, FP32 and FP16 storage, asserting which implementation ran) at the
# ARM levels, one entry per level. The lean build has no compiler stage; the harness compiles its
# one-op plans with compiler/passes, which the top-level CMakeLists adds for the lean build's tests
# only (nothing of it is linked into the runtime or installed). The x86 levels are filtered out, not
# skipped, so no skip is counted as a pass; the native build runs the harness in tests/conformance.
if(VILRT_RUNTIME_ONLY AND TARGET vilrt_compiler AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(_conf ${CMAKE_SOURCE_DIR}/tests/conformance)
  add_executable(test_conformance_cpu ${_conf}/case_table.cpp ${_conf}/cases_conv.cpp ${_conf}/cases_ops.cpp
    ${_conf}/cases_large.cpp ${_conf}/harness.cpp ${_conf}/test_cpu.cpp)
  target_include_directories(test_conformance_cpu PRIVATE ${_conf})
  target_link_libraries(test_conformance_cpu PRIVATE vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference vilrt_plan vilrt_plan_exec
    fmt::fmt GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_conformance_cpu PRIVATE VILRT_TEST_CPU_THREADS=${VILRT_DEPLOY_THREADS})
  set_target_properties(test_conformance_cpu PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(_lv_scalar "All/ConformanceCpu.*_scalar:All/ConformanceReference.*:ConformanceCpuPlan.*:ConformanceTable.*:ConformanceCompleteness.*")
  set(_lv_neon "All/ConformanceCpu.*_neon")
  set(_lv_neon_fp16 "All/ConformanceCpu.*_neon_fp16:All/ConformanceCpu.*_auto_nc4hw4")
  foreach(l scalar neon neon_fp16)
    add_test(NAME deploy.cpu_kernels_${l} COMMAND test_conformance_cpu --gtest_filter=${_lv_${l}})
    set_tests_properties(deploy.cpu_kernels_${l} PROPERTIES LABELS deploy TIMEOUT 900)
  endforeach()
endif()

# The CPU backend's thread pool alone under stress (tests/runtime/test_thread_pool.cpp), for the
# emulated build; the native build runs it in tests/runtime.
if(VILRT_RUNTIME_ONLY)
  add_executable(test_thread_pool ${CMAKE_SOURCE_DIR}/tests/runtime/test_thread_pool.cpp)
  target_link_libraries(test_thread_pool PRIVATE vilrt_cpu GTest::gtest GTest::gtest_main)
  set_target_properties(test_thread_pool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME deploy.thread_pool COMMAND test_thread_pool)
  set_tests_properties(deploy.thread_pool PROPERTIES LABELS deploy TIMEOUT 600)
endif()

# The embedding API example on the real frames (ORFD depth sequence, KITTI LiDAR scans).
# (examples/ is added after tests/: robot_app is named here before it exists, resolved at generate time.)
if(VILRT_RUNTIME_ONLY AND TARGET vilrt_api AND EXISTS ${VILRT_DATA_DIR}/orfd)
  add_test(NAME deploy.robot_app_orfd COMMAND robot_app --plan ${_dir}/lv96x320.plan --threads ${VILRT_DEPLOY_THREADS} --backend cpu
    --sequence ${VILRT_DATA_DIR}/orfd/y0613_1242 --layout orfd)
  add_test(NAME deploy.robot_app_kitti COMMAND robot_app --plan ${_dir}/lv96x320.plan --threads ${VILRT_DEPLOY_THREADS} --backend cpu
    --sequence ${VILRT_DATA_DIR}/kitti_object --layout kitti)
  set_tests_properties(deploy.robot_app_orfd deploy.robot_app_kitti PROPERTIES LABELS deploy TIMEOUT 900)
endif()
