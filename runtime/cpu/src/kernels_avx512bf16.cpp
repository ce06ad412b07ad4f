// The BF16 dot-product conv (AVX-512 + AVX512_BF16; compiled with those flags only, chosen at run
// time when the CPU has avx512_bf16 and EngineOptions::cpu.bf16 asks for it).
#define VILRT_CPU_ISA_AVX512 1
#define VILRT_CPU_BF16 1
#include "kernels_impl.h"

namespace vilrt::cpu {

ConvFn conv_gemm_bf16_avx512() { return conv_gemm_bf16; }

}  // namespace vilrt::cpu
