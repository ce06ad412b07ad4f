# tests/vulkan: device-layer tests (capabilities, allocator, pipeline cache, the texel families'
# encoding, grid tiling) with the validation layer on; LiteViLNet plans through the runtime core on
# the Vulkan backend (FP32, FP16 + FP32 islands, fallback). Every shader family against the reference
# kernels is in the conformance table (tests/conformance).
vilrt_add_gtest(test_vulkan
  SOURCES harness.cpp test_device.cpp test_texel.cpp test_grid.cpp
  LIBS vilrt_vulkan vilrt_reference)
if(TARGET vilrt_models AND TARGET vilrt_compiler AND TARGET vilrt_runtime)
  vilrt_add_gtest(test_vulkan_plan SOURCES harness.cpp test_plan.cpp test_engines.cpp test_attrs.cpp
    LIBS vilrt_runtime vilrt_vulkan vilrt_compiler vilrt_models vilrt_reference vilrt_plan_exec vilrt_test_litevilnet)
endif()
