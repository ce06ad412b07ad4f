# PyTorch fixture: seeded weights dump + an input pair and PyTorch's logits at 96x320.
find_program(VILRT_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
set(PT_DIR ${CMAKE_BINARY_DIR}/testdata/models_pt96)
add_test(NAME models.pytorch_fixture
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1 sh -c
    "mkdir -p ${PT_DIR} && ${VILRT_PYTHON} ${CMAKE_SOURCE_DIR}/models/python/export_weights.py -o ${PT_DIR}/lv.weights.bin --seed 3 && ${VILRT_PYTHON} ${CMAKE_SOURCE_DIR}/models/python/export_onnx.py --seed 3 --height 96 --width 320 --no-onnx --write-io ${PT_DIR}")
set_tests_properties(models.pytorch_fixture PROPERTIES FIXTURES_SETUP models_pt96 TIMEOUT 300)

vilrt_add_gtest(test_models SOURCES test_litevilnet.cpp LIBS vilrt_models vilrt_reference
  PROPERTIES FIXTURES_REQUIRED models_pt96)
target_compile_definitions(test_models PRIVATE VILRT_PT96_DIR="${PT_DIR}")

# Paper resolution (384x1248), PyTorch agreement: slow (about a minute of reference loops), run
# with `ctest -L slow`.
set(PT384_DIR ${CMAKE_BINARY_DIR}/testdata/models_pt384)
add_test(NAME models.pytorch_fixture_384
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1 sh -c
    "mkdir -p ${PT384_DIR} && ${VILRT_PYTHON} ${CMAKE_SOURCE_DIR}/models/python/export_weights.py -o ${PT384_DIR}/lv.weights.bin --seed 3 && ${VILRT_PYTHON} ${CMAKE_SOURCE_DIR}/models/python/export_onnx.py --seed 3 --height 384 --width 1248 --no-onnx --write-io ${PT384_DIR}")
set_tests_properties(models.pytorch_fixture_384 PROPERTIES FIXTURES_SETUP models_pt384 TIMEOUT 600 LABELS slow)
vilrt_add_gtest(test_models_slow SOURCES test_litevilnet_slow.cpp LIBS vilrt_models vilrt_reference
  PROPERTIES FIXTURES_REQUIRED models_pt384 LABELS slow)
target_compile_definitions(test_models_slow PRIVATE VILRT_PT384_DIR="${PT384_DIR}")
