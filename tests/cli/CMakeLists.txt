# The vilrt command line, end to end through the built binary.
set(VILRT_BIN $<TARGET_FILE:vilrt>)
set(T ${CMAKE_BINARY_DIR}/testdata/cli)
find_program(VILRT_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
file(MAKE_DIRECTORY ${T})

function(vilrt_cli_test name regex)
  add_test(NAME cli.${name} COMMAND ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}" TIMEOUT 300)
endfunction()

vilrt_cli_test(help "export-litevilnet.*import.*compile.*inspect.*run" ${VILRT_BIN} --help)
vilrt_cli_test(export_help "--height.*--width" ${VILRT_BIN} export-litevilnet --help)
add_test(NAME cli.export COMMAND ${VILRT_BIN} export-litevilnet --height 64 --width 96 -o ${T}/lv64.vgraph)
set_tests_properties(cli.export PROPERTIES FIXTURES_SETUP cli_model PASS_REGULAR_EXPRESSION "14.04M parameters")
vilrt_cli_test(inspect "parameters +14039247 +\\(14.04M\\).*msfm +10358987" ${VILRT_BIN} inspect ${T}/lv64.vgraph)
vilrt_cli_test(inspect_gmac "GMACs +10.166" ${VILRT_BIN} inspect ${CMAKE_BINARY_DIR}/testdata/cli/lv_full.vgraph)
add_test(NAME cli.export_full COMMAND ${VILRT_BIN} export-litevilnet -o ${T}/lv_full.vgraph)
set_tests_properties(cli.export_full PROPERTIES FIXTURES_SETUP cli_full)
set_tests_properties(cli.inspect_gmac PROPERTIES FIXTURES_REQUIRED cli_full)
# A 12-byte input file for a 1x3x64x96 input: the error states both sizes.
file(WRITE ${T}/short.f32 "0123456789ab")
vilrt_cli_test(run_wrong_size "size is 12 bytes, expected 73728 bytes \\(float32 tensor of shape 1x3x64x96\\)"
  ${VILRT_BIN} run ${T}/lv64.vgraph --load-inputs rgb:${T}/short.f32)
vilrt_cli_test(run_bad_name "'depth' is not an input of" ${VILRT_BIN} run ${T}/lv64.vgraph --load-inputs depth:${T}/short.f32)
vilrt_cli_test(run_dump "output logits +1x1x64x96 .*-> .*logits.f32" ${VILRT_BIN} run ${T}/lv64.vgraph --dump-outputs ${T}/out)
vilrt_cli_test(inspect_missing "no such file" ${VILRT_BIN} inspect ${T}/missing.vgraph)
vilrt_cli_test(inspect_not_a_model "not a .vgraph|not an ONNX|not ONNX|parse" ${VILRT_BIN} inspect ${T}/short.f32)
set_tests_properties(cli.inspect cli.run_wrong_size cli.run_bad_name cli.run_dump PROPERTIES FIXTURES_REQUIRED cli_model)

# compile -> inspect plan -> run plan
add_test(NAME cli.compile COMMAND ${VILRT_BIN} compile ${T}/lv64.vgraph -o ${T}/lv64.plan)
set_tests_properties(cli.compile PROPERTIES FIXTURES_REQUIRED cli_model FIXTURES_SETUP cli_plan
  PASS_REGULAR_EXPRESSION "arena: .* peak vs .* without reuse.*wrote")
vilrt_cli_test(inspect_plan "plan format [0-9]+ .*kernels: [0-9]+ .*ConvPointwise" ${VILRT_BIN} inspect ${T}/lv64.plan)
vilrt_cli_test(run_plan "plan executor: .*output logits +1x1x64x96" ${VILRT_BIN} run ${T}/lv64.plan --dump-outputs ${T}/plan_out)
vilrt_cli_test(compile_plan_input "is a compiled plan" ${VILRT_BIN} compile ${T}/lv64.plan -o ${T}/x.plan)
set_tests_properties(cli.inspect_plan cli.run_plan cli.compile_plan_input PROPERTIES FIXTURES_REQUIRED "cli_model;cli_plan")
# inspect on a plan: per device backend, the kernels it would send to the CPU (or why it is unavailable).
vilrt_cli_test(inspect_plan_backends
  "backends \\(kernels each would send to the CPU\\)\n(vulkan \\(.+\\): (all [0-9]+ kernels run on vulkan|[0-9]+ of [0-9]+ kernels on CPU)|vulkan: unavailable \\(.+\\)|vulkan: not in this build)\n"
  ${VILRT_BIN} inspect ${T}/lv64.plan)
# No Vulkan driver (the loader finds no ICD): one line saying so, exit 0.
vilrt_cli_test(inspect_plan_no_vulkan "\nvulkan: (unavailable \\(.+\\)|not in this build)\n"
  ${CMAKE_COMMAND} -E env VK_ICD_FILENAMES=/nonexistent/vilrt-no-icd.json VK_DRIVER_FILES=/nonexistent/vilrt-no-icd.json
  ${VILRT_BIN} inspect ${T}/lv64.plan --backend vulkan)
vilrt_cli_test(inspect_plan_cpu "\ncpu \\(.+\\): all [0-9]+ kernels run on cpu\n" ${VILRT_BIN} inspect ${T}/lv64.plan --backend cpu)
vilrt_cli_test(inspect_plan_bad_backend "--backend 'tpu' is not a backend of this build's table \\(cpu, vulkan\\)"
  ${VILRT_BIN} inspect ${T}/lv64.plan --backend tpu)
set_tests_properties(cli.inspect_plan_backends cli.inspect_plan_no_vulkan cli.inspect_plan_cpu cli.inspect_plan_bad_backend
  PROPERTIES FIXTURES_REQUIRED "cli_model;cli_plan")

# run PLAN --backend on one real KITTI frame (vilrt segment --dump-inputs writes the network inputs):
# the plan executor (reference kernels), the CPU engine and the Vulkan engine; outputs compared;
# --fallback strict refuses a plan with a kernel forced onto the CPU, naming it.
set(KO ${VILRT_DATA_DIR}/kitti_object)
if(TARGET vilrt_api AND EXISTS ${KO}/image_2/000000.png)
  add_test(NAME cli.run_backend_inputs COMMAND ${VILRT_BIN} segment --plan ${T}/lv64.plan --rgb ${KO}/image_2/000000.png
    --lidar ${KO}/velodyne/000000.bin --calib ${KO}/calib/000000.txt --backend cpu --threads 2 -o ${T}/seg --dump-inputs ${T}/seg_in)
  set_tests_properties(cli.run_backend_inputs PROPERTIES FIXTURES_REQUIRED "cli_model;cli_plan" FIXTURES_SETUP cli_real_inputs
    PASS_REGULAR_EXPRESSION "dumped +.*geo.f32" TIMEOUT 300)
  set(IN rgb:${T}/seg_in/rgb.f32,geo:${T}/seg_in/geo.f32)
  vilrt_cli_test(run_backend_reference "plan executor: .*output logits +1x1x64x96 .*-> "
    ${VILRT_BIN} run ${T}/lv64.plan --load-inputs ${IN} --dump-outputs ${T}/run_reference)
  vilrt_cli_test(run_backend_cpu "backend cpu.*\nsegment kernels 0\\.\\.[0-9]+ \\([0-9]+ kernel\\(s\\)\\) ran on cpu\n.*output logits +1x1x64x96 .*-> "
    ${VILRT_BIN} run ${T}/lv64.plan --backend cpu --threads 2 --load-inputs ${IN} --dump-outputs ${T}/run_cpu)
  vilrt_cli_test(run_backend_vulkan "backend vulkan.*\nsegment kernels 0\\.\\.[0-9]+ \\([0-9]+ kernel\\(s\\)\\) ran on vulkan\n.*output logits +1x1x64x96 .*-> "
    ${VILRT_BIN} run ${T}/lv64.plan --backend vulkan --threads 2 --load-inputs ${IN} --dump-outputs ${T}/run_vulkan)
  # A kind forced onto the CPU: allowed, the segments say which backend ran what; strict, refused naming the kernel.
  vilrt_cli_test(run_backend_vulkan_fallback "ran on vulkan\n.*ran on cpu\n.*kernel [0-9]+ '[^']+' \\(Resize\\) on cpu: kind forced onto the CPU"
    ${VILRT_BIN} run ${T}/lv64.plan --backend vulkan --threads 2 --cpu-kinds Resize --load-inputs ${IN})
  vilrt_cli_test(run_backend_strict "cannot run [0-9]+ kernel\\(s\\) of the plan \\(FallbackPolicy::Strict\\):\n +kernel [0-9]+ '[^']+' \\(Resize\\): kind forced onto the CPU"
    ${VILRT_BIN} run ${T}/lv64.plan --backend vulkan --fallback strict --cpu-kinds Resize --load-inputs ${IN})
  set_tests_properties(cli.run_backend_reference PROPERTIES FIXTURES_REQUIRED "cli_plan;cli_real_inputs" FIXTURES_SETUP cli_run_reference)
  set_tests_properties(cli.run_backend_cpu PROPERTIES FIXTURES_REQUIRED "cli_plan;cli_real_inputs" FIXTURES_SETUP cli_run_cpu)
  set_tests_properties(cli.run_backend_vulkan PROPERTIES FIXTURES_REQUIRED "cli_plan;cli_real_inputs" FIXTURES_SETUP cli_run_vulkan)
  set_tests_properties(cli.run_backend_vulkan_fallback cli.run_backend_strict PROPERTIES FIXTURES_REQUIRED "cli_plan;cli_real_inputs")
  # FP32 plan: both backends within 1e-4 (normwise) of the reference kernels.
  add_test(NAME cli.run_backend_cpu_matches_reference COMMAND ${VILRT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/compare_f32.py
    ${T}/run_cpu ${T}/run_reference 1e-4)
  add_test(NAME cli.run_backend_vulkan_matches_reference COMMAND ${VILRT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/compare_f32.py
    ${T}/run_vulkan ${T}/run_reference 1e-4)
  set_tests_properties(cli.run_backend_cpu_matches_reference PROPERTIES FIXTURES_REQUIRED "cli_run_cpu;cli_run_reference")
  set_tests_properties(cli.run_backend_vulkan_matches_reference PROPERTIES FIXTURES_REQUIRED "cli_run_vulkan;cli_run_reference")
  # The validation layer enabled from the environment (VK_INSTANCE_LAYERS) reports nothing.
  add_test(NAME cli.run_backend_vulkan_env_validation COMMAND ${CMAKE_COMMAND} -E env VK_INSTANCE_LAYERS=VK_LAYER_KHRONOS_validation
    ${VILRT_BIN} run ${T}/lv64.plan --backend vulkan --threads 2 --load-inputs ${IN})
  set_tests_properties(cli.run_backend_vulkan_env_validation PROPERTIES FIXTURES_REQUIRED "cli_plan;cli_real_inputs" TIMEOUT 300
    PASS_REGULAR_EXPRESSION "ran on vulkan\n.*output logits" FAIL_REGULAR_EXPRESSION "Validation Error|VUID-|Validation Warning")
endif()
vilrt_cli_test(run_backend_on_model "--backend cpu runs plan files" ${VILRT_BIN} run ${T}/lv64.vgraph --backend cpu)
set_tests_properties(cli.run_backend_on_model PROPERTIES FIXTURES_REQUIRED cli_model)

# ONNX straight into inspect / import / compile (PyTorch export at 64x96, opset 17).
add_test(NAME cli.onnx_export COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1
  ${VILRT_PYTHON} ${CMAKE_SOURCE_DIR}/models/python/export_onnx.py --height 64 --width 96 --opset 17 -o ${T}/lv64.onnx)
set_tests_properties(cli.onnx_export PROPERTIES FIXTURES_SETUP cli_onnx TIMEOUT 300)
vilrt_cli_test(inspect_onnx "output +logits +float32 1x1x64x96.*parameters +14021096" ${VILRT_BIN} inspect ${T}/lv64.onnx)
vilrt_cli_test(import_onnx "wrote .*lv64_onnx.vgraph" ${VILRT_BIN} import ${T}/lv64.onnx -o ${T}/lv64_onnx.vgraph)
vilrt_cli_test(compile_onnx "kernels: .*wrote .*lv64_onnx.plan" ${VILRT_BIN} compile ${T}/lv64.onnx --fp16 -o ${T}/lv64_onnx.plan)
vilrt_cli_test(shapes_on_vgraph "--shapes applies to ONNX models" ${VILRT_BIN} inspect ${T}/lv64.vgraph --shapes rgb:1x3x64x96)
set_tests_properties(cli.inspect_onnx cli.import_onnx cli.compile_onnx PROPERTIES FIXTURES_REQUIRED cli_onnx)
set_tests_properties(cli.shapes_on_vgraph PROPERTIES FIXTURES_REQUIRED cli_model)
