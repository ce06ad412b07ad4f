// The CPU kernels, written once over the SIMD layer (simd.h) and compiled once per ISA level by
// kernels_<isa>.cpp. One header per kernel family under impl/, all in an anonymous namespace
// (internal linkage); the only export of a unit is its KernelTable (or the BF16 conv).
#pragma once

#include "impl/common.h"
#include "impl/conv_gemm.h"
#include "impl/winograd.h"
#include "impl/depthwise.h"
#include "impl/pw_dw.h"
#include "impl/eltwise.h"
#include "impl/reduce.h"
#include "impl/dense.h"
#include "impl/resize.h"
#include "impl/attention.h"
#include "impl/se_pw.h"

#define VILRT_KERNEL_TABLE(ISA)                                                                                       \
  {ISA,          MR,          NT,      VW,     conv_gemm,         conv_dw,         unary,  binary, gate_blend, copy, \
   channel_affine, global_avg_pool, reduce_mean3, softmax_rows, layer_norm_rows, matmul, gemm_bt, resize,           \
   squeeze_excite, eca,       coord_attention, global_query_attention, pw_dw, conv_winograd, se_pw}

#include "impl/conv_gemm_bf16.h"  // empty unless VILRT_CPU_BF16
