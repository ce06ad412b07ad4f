vilrt_add_gtest(test_ir SOURCES test_graph.cpp test_loader_errors.cpp LIBS vilrt_ir)
