# tests/compiler: graph passes, plan format, lowering, plain plan executor, LiteViLNet end to end.
set(_compiler_test_libs vilrt_compiler vilrt_plan vilrt_plan_exec vilrt_reference vilrt_ir)
vilrt_add_gtest(test_compiler_passes SOURCES test_passes.cpp LIBS ${_compiler_test_libs})
vilrt_add_gtest(test_compiler_equivalent_forms SOURCES test_equivalent_forms.cpp LIBS ${_compiler_test_libs})
vilrt_add_gtest(test_compiler_plan_format SOURCES test_plan_format.cpp LIBS ${_compiler_test_libs})
vilrt_add_gtest(test_compiler_lowering SOURCES test_lowering.cpp LIBS ${_compiler_test_libs})
if(TARGET vilrt_models)
  vilrt_add_gtest(test_compiler_litevilnet SOURCES test_litevilnet.cpp LIBS ${_compiler_test_libs} vilrt_models vilrt_test_litevilnet)
endif()

# PyTorch-exported LiteViLNet through the compiler (needs the ONNX frontend and Debian's python3
# with torch + onnx; the export runs at build time, so a missing package fails the build).
if(TARGET vilrt_onnx)
  find_program(VILRT_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
  set(_pydir ${CMAKE_SOURCE_DIR}/models/python)
  set(_outs)
  foreach(v "13;keepbn;--keep-bn" "17;folded;")
    list(GET v 0 opset)
    list(GET v 1 tag)
    list(GET v 2 flag)
    set(dir ${CMAKE_BINARY_DIR}/compiler_onnx/op${opset}_${tag})
    add_custom_command(OUTPUT ${dir}/model.onnx ${dir}/logits.f32
      COMMAND ${CMAKE_COMMAND} -E make_directory ${dir}
      COMMAND ${VILRT_PYTHON3} ${_pydir}/export_onnx.py --height 96 --width 320 --opset ${opset} ${flag}
              -o ${dir}/model.onnx --write-io ${dir} > ${dir}/export.log
      DEPENDS ${_pydir}/export_onnx.py ${_pydir}/litevilnet.py
      COMMENT "PyTorch export for the compiler tests: LiteViLNet 96x320 opset ${opset} ${tag}")
    list(APPEND _outs ${dir}/model.onnx)
  endforeach()
  add_custom_target(compiler_onnx_models DEPENDS ${_outs})
  vilrt_add_gtest(test_compiler_onnx SOURCES test_onnx_compile.cpp LIBS ${_compiler_test_libs} vilrt_onnx)
  add_dependencies(test_compiler_onnx compiler_onnx_models)
endif()
