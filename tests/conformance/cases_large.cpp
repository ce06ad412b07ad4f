// The large cases of the conformance table: sizes beyond the limits a CPU Vulkan implementation has
// (lavapipe: 65,535 workgroups per grid dimension; an invocation ended silently after 65,535 loop
// iterations), so every backend is checked where split loops and tiled grids matter: the unfused
// attention of LiteViLNet at 384x1248 (q 1xC against K / V of C x 119,808 positions), softmax over
// 119,808 positions and over rows beyond a grid dimension, 1xN means over >= 200,000 elements and
// planes of 4.2M pixels, element-wise ops over more than 65,535 x local-size elements.
// One case per kind (matmul, softmax, reduce, element-wise) is in the fast suite; the rest are slow.
#include "case_table.h"

namespace vilrt::conformance {
namespace {

using ir::OpType;
using I = std::vector<int64_t>;

constexpr int64_t kPositions = 119808;  // 192 x 624: LiteViLNet's attention at 384x1248

Case large(std::string name, bool slow, std::function<Built(Builder&)> f) {
  Case c{std::move(name), [f] {
           Builder b;
           return f(b);
         }};
  c.large = true;
  c.slow = slow;
  return c;
}

}  // namespace

void add_large_cases(std::vector<Case>& v) {
  const int64_t C = 24;
  // out = attn [1, 1, N] x V^T [1, N, C]: K = 119,808 > 65,535 loop iterations (split into partial sums)
  v.push_back(large("large_MatMul_attn_by_V_K119808", false, [C](Builder& b) {
    return b.done(OpType::MatMul, {b.in({1, 1, kPositions}, 0.f, 1e-4f), b.in({1, kPositions, C})});
  }));
  // scores = q [1, 1, C] x K [1, C, N]: one invocation per position
  v.push_back(large("large_MatMul_q_by_K_N119808", true, [C](Builder& b) {
    return b.done(OpType::MatMul, {b.in({1, 1, C}), b.in({1, C, kPositions})});
  }));
  // batched, a broadcast operand, K just above the split point
  v.push_back(large("large_MatMul_batch3_K40000_broadcastB", true, [](Builder& b) {
    return b.done(OpType::MatMul, {b.in({3, 2, 40000}), b.in({1, 40000, 5})});
  }));
  v.push_back(large("large_Softmax_N119808", false, [](Builder& b) {
    return b.done(OpType::Softmax, {b.in({1, 1, kPositions}, -4.f, 4.f)}, {{"axis", int64_t(-1)}});
  }));
  // logits whose sum of exp exceeds FP16's range
  v.push_back(large("large_Softmax_N120000_wide", true, [](Builder& b) {
    return b.done(OpType::Softmax, {b.in({1, 1, 120000}, -3.f, 3.f)}, {{"axis", int64_t(-1)}});
  }));
  // one workgroup per row: 66,000 rows > 65,535 workgroups in a grid dimension
  v.push_back(large("large_Softmax_66000_rows_of_2", true, [](Builder& b) {
    return b.done(OpType::Softmax, {b.in({66000, 2}, -2.f, 2.f)}, {{"axis", int64_t(-1)}});
  }));
  // axis 1 of [1, N, 2]: 2 rows strided by 2, each of N
  v.push_back(large("large_Softmax_axis1_119808x2", true, [](Builder& b) {
    return b.done(OpType::Softmax, {b.in({1, kPositions, 2}, -3.f, 3.f)}, {{"axis", int64_t(1)}});
  }));
  // Means take inputs in [0, 1]: the mean of values that cancel (uniform in [-1, 1]: about 0 over
  // millions of elements) is ill-conditioned, so a relative bound would measure the cancellation,
  // not the kernel (an FP32 sum over 4.2M such values is off by ~2e-4 of their near-zero mean).
  v.push_back(large("large_ReduceMean_1x200003", false, [](Builder& b) {
    return b.done(OpType::ReduceMean, {b.in({1, 1, 1, 200003}, 0.f, 1.f)}, {{"axes", I{3}}, {"keepdims", int64_t(1)}});
  }));
  v.push_back(large("large_GlobalAveragePool_1x200003", true, [](Builder& b) {
    return b.done(OpType::GlobalAveragePool, {b.in({1, 1, 1, 200003}, 0.f, 1.f)});
  }));
  // a plane of more pixels than CPU implementations run loop iterations per invocation (two passes)
  v.push_back(large("large_GlobalAveragePool_5x260x257", true, [](Builder& b) {
    return b.done(OpType::GlobalAveragePool, {b.in({1, 5, 260, 257}, 0.f, 1.f)});
  }));
  // 4.2M pixels: more than 64 x 65,535 for one workgroup of the storage-buffer mean
  v.push_back(large("large_GlobalAveragePool_2048x2053", true, [](Builder& b) {
    return b.done(OpType::GlobalAveragePool, {b.in({1, 1, 2048, 2053}, 0.f, 1.f)});
  }));
  // [1, 1, 70000, 61]: 4.27M elements > 65,535 x 64; rows beyond a grid dimension for the
  // storage-buffer shader, texels beyond it for the texel shader
  v.push_back(large("large_Sigmoid_1x1x70000x61", false, [](Builder& b) {
    return b.done(OpType::Sigmoid, {b.in({1, 1, 70000, 61}, -4.f, 4.f)});
  }));
  // n * c beyond a grid dimension, with a broadcast row
  v.push_back(large("large_Add_66000x1x1x3_bcast", true, [](Builder& b) {
    return b.done(OpType::Add, {b.in({66000, 1, 1, 3}), b.in({1, 1, 1, 3})});
  }));
  // fused attention over N = 240 x 500 = 120,000 positions (rank-4 K / V, so NC4HW4 too), scores
  // spread enough that sum exp(s - max) is far above 65,504: FP32 reduction required
  v.push_back(large("large_GlobalQueryAttention_D8_N120000", true, [](Builder& b) {
    return b.done(OpType::GlobalQueryAttention, {b.in({1, 8}, -2.f, 2.f), b.in({1, 8, 240, 500}), b.in({1, 8, 240, 500})},
                  {{"scale", 0.35355339f}});
  }));
}

}  // namespace vilrt::conformance
