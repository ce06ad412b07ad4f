add_library(vilrt_models STATIC src/builder.cpp src/litevilnet.cpp src/weight_dump.cpp)
target_include_directories(vilrt_models PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_models PUBLIC vilrt_ir PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(vilrt_models PRIVATE -Wall -Wextra)
