# tests/cpu: the CPU backend — every kernel kind against the reference kernels (generic harness,
# FP32 and FP16 storage, every ISA level this CPU has), and LiteViLNet end to end.
vilrt_add_gtest(test_cpu_kernels SOURCES test_kernels.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference vilrt_plan fmt::fmt)
if(TARGET vilrt_models AND TARGET vilrt_compiler)
  vilrt_add_gtest(test_cpu_litevilnet SOURCES test_litevilnet.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_models vilrt_reference vilrt_test_litevilnet)
endif()
if(TARGET vilrt_compiler)
  vilrt_add_gtest(test_cpu_fusion SOURCES test_fusion.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference)
endif()
