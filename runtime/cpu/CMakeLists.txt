# runtime/cpu: the CPU backend. Kernels are written once (src/impl/<family>.h over the SIMD layer
# src/simd.h, gathered by src/kernels_impl.h) and compiled per ISA level in separate translation
# units with their own flags; the level is picked at run time (isa.cpp). src/ops/: plan kernels bound
# to those kernels (one file per op family, binding helpers, the kind -> factory dispatch table).
# Only the target architecture's levels are built:
#   x86-64:  scalar, avx2, avx512, avx512bf16 (the BF16 dot-product conv)
#   aarch64: scalar, neon (ASIMD, the armv8-a baseline), neon-fp16 (armv8.2-a+fp16+dotprod)
# No -m / -march flag is given outside the unit it belongs to.
add_library(vilrt_cpu STATIC
  src/cpu_backend.cpp src/isa.cpp src/thread_pool.cpp src/kernels_common.cpp src/kernels_scalar.cpp
  src/ops/binding.cpp src/ops/table.cpp src/ops/conv.cpp src/ops/fusion.cpp src/ops/eltwise.cpp src/ops/reduce.cpp
  src/ops/dense.cpp src/ops/resize.cpp src/ops/attention.cpp src/ops/generic.cpp src/ops/relayout.cpp)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(vilrt_cpu PRIVATE src/kernels_avx2.cpp src/kernels_avx512.cpp src/kernels_avx512bf16.cpp)
  set_source_files_properties(src/kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-mf16c")
  set_source_files_properties(src/kernels_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx512bw;-mavx512vl;-mavx512dq;-mavx2;-mfma;-mf16c;-mbmi2;-Wno-maybe-uninitialized")
  set_source_files_properties(src/kernels_avx512bf16.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx512bw;-mavx512vl;-mavx512dq;-mavx512bf16;-mavx2;-mfma;-mf16c;-mbmi2;-Wno-maybe-uninitialized;-Wno-unused-function")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  target_sources(vilrt_cpu PRIVATE src/kernels_neon.cpp src/kernels_neon_fp16.cpp)
  set_source_files_properties(src/kernels_neon.cpp PROPERTIES COMPILE_OPTIONS "-march=armv8-a")
  set_source_files_properties(src/kernels_neon_fp16.cpp PROPERTIES COMPILE_OPTIONS "-march=armv8.2-a+fp16+dotprod")
else()
  message(STATUS "vilrt: CPU backend for ${CMAKE_SYSTEM_PROCESSOR}: scalar kernels only")
endif()
target_include_directories(vilrt_cpu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vilrt_cpu PUBLIC vilrt_runtime_api vilrt_plan PRIVATE vilrt_plan_exec vilrt_reference fmt::fmt Threads::Threads)
target_compile_options(vilrt_cpu PRIVATE -Wall -Wextra -O3)
