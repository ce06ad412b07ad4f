# compiler/onnx: the ONNX frontend (ONNX opsets 11..17 -> ir::Graph), on Debian's libonnx-dev
# (generated onnx-ml.pb.h + libonnx_proto) and libprotobuf-dev.
find_package(Protobuf REQUIRED)
find_package(ONNX CONFIG REQUIRED)

add_library(vilrt_onnx STATIC
  src/importer.cpp src/op_table.cpp src/ops_nn.cpp src/ops_shape.cpp src/ops_einsum.cpp src/forms.cpp src/context.cpp
  src/const.cpp src/proto.cpp src/passes.cpp src/model_file.cpp)
target_include_directories(vilrt_onnx PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# The IR clean-up after the import runs compiler/passes' folding, pattern and dead-code passes
# (vilrt_compiler does not depend on the frontend: no cycle); model_file.cpp sniffs plan files.
target_link_libraries(vilrt_onnx PUBLIC vilrt_ir PRIVATE vilrt_compiler vilrt_reference vilrt_plan onnx_proto protobuf::libprotobuf)
target_compile_options(vilrt_onnx PRIVATE -Wall -Wextra)
