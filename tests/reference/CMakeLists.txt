vilrt_add_gtest(test_reference SOURCES test_kernels.cpp test_executor.cpp LIBS vilrt_reference)
