# tests/onnx: the ONNX frontend against PyTorch. Python (Debian's /usr/bin/python3 with torch and
# onnx) runs as part of building these tests: a missing interpreter or package fails the build,
# and therefore the tests — it never skips them.
find_program(VILRT_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
find_package(Protobuf REQUIRED)
find_package(ONNX CONFIG REQUIRED)

set(PYDIR ${CMAKE_SOURCE_DIR}/models/python)

# LiteViLNet at 96x320: opset 13/17 x BatchNorm folded/kept, with PyTorch's logits.
set(E2E_DIR ${CMAKE_BINARY_DIR}/onnx_e2e)
set(E2E_OUTPUTS)
foreach(opset 13 17)
  foreach(bn folded keepbn)
    set(dir ${E2E_DIR}/op${opset}_${bn})
    set(flag)
    if(bn STREQUAL "keepbn")
      set(flag --keep-bn)
    endif()
    add_custom_command(OUTPUT ${dir}/model.onnx ${dir}/logits.f32
      COMMAND ${CMAKE_COMMAND} -E make_directory ${dir}
      COMMAND ${VILRT_PYTHON} ${PYDIR}/export_onnx.py --height 96 --width 320 --opset ${opset} ${flag}
              -o ${dir}/model.onnx --write-io ${dir} > ${dir}/export.log
      DEPENDS ${PYDIR}/export_onnx.py ${PYDIR}/litevilnet.py
      COMMENT "PyTorch export: LiteViLNet 96x320 opset ${opset} ${bn}")
    list(APPEND E2E_OUTPUTS ${dir}/model.onnx)
  endforeach()
endforeach()
add_custom_target(onnx_e2e_models DEPENDS ${E2E_OUTPUTS})

# Per-op cases: tiny torch modules exported at opsets 11/13/17 with PyTorch's outputs.
set(CASES_DIR ${CMAKE_BINARY_DIR}/onnx_cases)
add_custom_command(OUTPUT ${CASES_DIR}/manifest.json
  COMMAND ${VILRT_PYTHON} ${PYDIR}/onnx_op_cases.py --out ${CASES_DIR} > ${CMAKE_BINARY_DIR}/onnx_cases.log
  DEPENDS ${PYDIR}/onnx_op_cases.py
  COMMENT "PyTorch export: per-op ONNX cases")
add_custom_target(onnx_op_cases DEPENDS ${CASES_DIR}/manifest.json)

vilrt_add_gtest(test_onnx_litevilnet SOURCES test_onnx_litevilnet.cpp
  LIBS vilrt_onnx vilrt_reference vilrt_ir)
target_compile_definitions(test_onnx_litevilnet PRIVATE VILRT_PYTHON="${VILRT_PYTHON}")
add_dependencies(test_onnx_litevilnet onnx_e2e_models)
add_test(NAME slow_litevilnet_384x1248
  COMMAND test_onnx_litevilnet --gtest_also_run_disabled_tests --gtest_filter=slow_litevilnet.*)
set_tests_properties(slow_litevilnet_384x1248 PROPERTIES LABELS slow TIMEOUT 1800)

vilrt_add_gtest(test_onnx_ops SOURCES test_onnx_ops.cpp
  LIBS vilrt_onnx vilrt_reference vilrt_ir nlohmann_json::nlohmann_json)
add_dependencies(test_onnx_ops onnx_op_cases)

vilrt_add_gtest(test_onnx_errors SOURCES test_onnx_errors.cpp
  LIBS vilrt_onnx vilrt_reference vilrt_ir onnx_proto protobuf::libprotobuf)

# The importer and the native compile path fuse HardSwish / GELU / LayerNorm through the same pass.
vilrt_add_gtest(test_onnx_patterns SOURCES test_onnx_patterns.cpp
  LIBS vilrt_onnx vilrt_compiler vilrt_reference vilrt_ir onnx_proto protobuf::libprotobuf)

vilrt_add_gtest(test_onnx_fuzz_corpus SOURCES test_onnx_fuzz_corpus.cpp LIBS vilrt_onnx vilrt_ir)

# libFuzzer target (clang only): cmake -DVILRT_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
#   -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_FLAGS="-fsanitize=address,fuzzer-no-link" ...; see docs/onnx.md.
option(VILRT_FUZZ "Build the libFuzzer target fuzz_onnx_import (needs clang)" OFF)
if(VILRT_FUZZ)
  add_executable(fuzz_onnx_import fuzz/fuzz_onnx_import.cpp)
  target_link_libraries(fuzz_onnx_import PRIVATE vilrt_onnx vilrt_ir)
  target_compile_options(fuzz_onnx_import PRIVATE -fsanitize=fuzzer,address)
  target_link_options(fuzz_onnx_import PRIVATE -fsanitize=fuzzer,address)
endif()

# Other exporters' forms (Clip, Einsum, Gemm transA, torch.lerp's Where, written-out softmax /
# sigmoid, ReLU6 HardSwish) on the reference executor; partial batch broadcasting on the CPU engine.
vilrt_add_gtest(test_onnx_forms SOURCES test_onnx_forms.cpp
  LIBS vilrt_onnx vilrt_compiler vilrt_runtime vilrt_reference vilrt_ir onnx_proto protobuf::libprotobuf)
