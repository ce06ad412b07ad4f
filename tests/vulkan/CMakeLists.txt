# tests/vulkan: every shader family against the reference kernels on lavapipe (or any device), with
# the validation layer on and zero validation messages as a pass criterion; device-layer tests.
vilrt_add_gtest(test_vulkan
  SOURCES harness.cpp test_device.cpp test_kernels.cpp
  LIBS vilrt_vulkan vilrt_reference)
