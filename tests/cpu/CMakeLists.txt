# tests/cpu: the CPU backend on whole plans — fusion and LiteViLNet end to end. Kernel tests (every
# kernel kind against the reference, every ISA level) are in the conformance table (tests/conformance).
if(TARGET vilrt_models AND TARGET vilrt_compiler)
  vilrt_add_gtest(test_cpu_litevilnet SOURCES test_litevilnet.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_models vilrt_reference vilrt_test_litevilnet)
endif()
if(TARGET vilrt_compiler)
  vilrt_add_gtest(test_cpu_fusion SOURCES test_fusion.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference)
  vilrt_add_gtest(test_cpu_padded_planes SOURCES test_padded_planes.cpp LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference)
endif()
