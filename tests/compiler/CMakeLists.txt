# tests/compiler: graph passes, plan format, lowering, plain plan executor, LiteViLNet end to end.
set(_compiler_test_libs vilrt_compiler vilrt_plan vilrt_plan_exec vilrt_reference vilrt_ir)
vilrt_add_gtest(test_compiler_passes SOURCES test_passes.cpp LIBS ${_compiler_test_libs})
vilrt_add_gtest(test_compiler_plan_format SOURCES test_plan_format.cpp LIBS ${_compiler_test_libs})
vilrt_add_gtest(test_compiler_lowering SOURCES test_lowering.cpp LIBS ${_compiler_test_libs})
if(TARGET vilrt_models)
  vilrt_add_gtest(test_compiler_litevilnet SOURCES test_litevilnet.cpp LIBS ${_compiler_test_libs} vilrt_models)
endif()
