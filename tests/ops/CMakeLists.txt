# tests/ops: the op table (ir/include/vilrt/ir/ops.def) — its stored codes, its defaults, and its
# completeness: a reference kernel per op, an ONNX mapping or an internal mark. Every activation on
# the CPU and Vulkan backends (unless marked unsupported) is a case of the conformance table
# (tests/conformance).
vilrt_add_gtest(test_ir_op_table SOURCES test_op_table.cpp
  LIBS vilrt_ir vilrt_plan vilrt_reference vilrt_onnx vilrt_compiler)
if(TARGET vilrt_cpu AND TARGET vilrt_compiler)
  vilrt_add_gtest(test_compiler_op_fusion SOURCES test_fusion.cpp
    LIBS vilrt_runtime vilrt_cpu vilrt_compiler vilrt_reference)
endif()
