// Lowering on small graphs, each executed by the plain plan executor against the reference
// executor: kernel kinds, layouts and reorders, reshape views, concat elimination, FP16 storage,
// FP32 islands and --fp32-node, memory planning.
#include "test_util.h"

namespace vilrt::testing {
namespace {

using namespace vilrt::compiler;

// These tests exercise the packed (NC4HW4) lowering; Auto picks it only for the Vulkan backend.
CompileOptions packed() {
  CompileOptions o;
  o.layout = LayoutPolicy::Packed;
  return o;
}
using plan::DType;
using plan::KernelKind;
using plan::Layout;

// A decoder-like block: upsample + skip conv, concatenated, then convs; plus a 2-D tail.
ir::Graph decoder_block(int64_t cin, int64_t cskip) {
  G b;
  b.g.add_input("x", {1, cin, 4, 6});
  b.g.add_input("skip", {1, cskip, 8, 12});
  std::string u = b.g.add_node(OpType::Resize, "up", {"x"},
                               {{"mode", std::string("linear")}, {"coordinate_transformation_mode", std::string("pytorch_half_pixel")},
                                {"scales", std::vector<float>{1.f, 1.f, 2.f, 2.f}}});
  std::string s = b.conv("skipconv", "skip", cskip, 8, 1);
  std::string y = b.op(OpType::Concat, "cat", {u, s}, {{"axis", int64_t(1)}});
  y = b.op(OpType::Relu, "r", {b.bn("bn", b.conv("c", y, cin + 8, 8, 3, 1, 1, false), 8)});
  b.g.add_output(y);
  std::string p = b.reshape("flat", b.op(OpType::GlobalAveragePool, "gap", {y}), {1, 8});
  p = b.g.add_node(OpType::Gemm, "fc", {p, b.w("fc.w", {5, 8}), b.w("fc.b", {5})}, {{"transB", int64_t(1)}});
  b.g.add_output(b.op(OpType::Softmax, "prob", {p}, {{"axis", int64_t(-1)}}));
  ir::verify(b.g);
  return b.g;
}

TEST(Lowering, PackedPlanMatchesReferenceWithConcatEliminated) {
  const ir::Graph g = decoder_block(8, 6);
  const auto r = compile(g, packed());
  EXPECT_LE(plan_vs_reference(g, r.plan), 1e-5);
  EXPECT_EQ(r.summary.concats_eliminated, 1);
  for (const auto& k : r.plan.kernels) EXPECT_NE(k.kind, KernelKind::Concat);
  // the producers write channel-slice views of the concat buffer
  int views = 0;
  for (const auto& b : r.plan.bindings)
    if (b.view_of >= 0 && (b.name == "up" || b.name == "skipconv")) {
      ++views;
      EXPECT_EQ(b.layout, Layout::NC4HW4);
      EXPECT_FALSE(b.is_dense());
    }
  EXPECT_EQ(views, 2);
  // reorders: x and skip in, the conv output out; the GAP output is read plain as a free view
  EXPECT_EQ(r.summary.reorders, 3);
  EXPECT_EQ(r.summary.kernels_by_kind.at("Reorder"), 3);
}

TEST(Lowering, MisalignedConcatIsKeptInPackedLayoutButEliminatedInPlain) {
  const ir::Graph g = decoder_block(6, 5);  // first input has 6 channels: not a whole NC4HW4 block
  const auto pk = compile(g, packed());
  EXPECT_EQ(pk.summary.concats_eliminated, 0);
  EXPECT_LE(plan_vs_reference(g, pk.plan), 1e-5);
  CompileOptions o = packed();
  o.layout = LayoutPolicy::Plain;
  const auto plain = compile(g, o);
  EXPECT_EQ(plain.summary.concats_eliminated, 1);
  EXPECT_EQ(plain.summary.reorders, 0);
  EXPECT_LE(plan_vs_reference(g, plain.plan), 1e-5);
  for (const auto& b : plain.plan.bindings) EXPECT_EQ(b.layout, Layout::Plain);
}

TEST(Lowering, ConvKindsAndTypedParams) {
  G b;
  b.g.add_input("x", {1, 8, 9, 9});
  std::string y = b.conv("dw", "x", 8, 8, 5, 2, 8);
  y = b.conv("pw", y, 8, 12, 1);
  y = b.op(OpType::HardSwish, "act", {b.conv("full", y, 12, 4, 3)});
  b.g.add_output(y);
  const auto r = compile(b.g, packed());
  EXPECT_LE(plan_vs_reference(b.g, r.plan), 1e-5);
  std::map<std::string, const plan::Kernel*> by;
  for (const auto& k : r.plan.kernels) by[k.name] = &k;
  ASSERT_TRUE(by.count("dw") && by.count("pw") && by.count("full"));
  EXPECT_EQ(by["dw"]->kind, KernelKind::ConvDepthwise);
  EXPECT_EQ(by["dw"]->conv.kernel_h, 5);
  EXPECT_EQ(by["dw"]->conv.stride_w, 2);
  EXPECT_EQ(by["dw"]->conv.groups, 8);
  EXPECT_EQ(by["pw"]->kind, KernelKind::ConvPointwise);
  EXPECT_EQ(by["full"]->kind, KernelKind::Conv2d);
  EXPECT_EQ(by["full"]->epilogue.activation, plan::Activation::HardSwish);
  EXPECT_TRUE(by["full"]->epilogue.has_bias);
  EXPECT_EQ(by["full"]->fused_from, (std::vector<std::string>{"full", "act"}));
}

TEST(Lowering, Fp16StorageWithFp32IslandsAndOverrides) {
  const ir::Graph g = decoder_block(8, 6);
  CompileOptions o = packed();
  o.fp16 = true;
  const auto r = compile(g, o);
  EXPECT_TRUE(r.plan.features.fp16_storage);
  EXPECT_FALSE(r.plan.features.fp16_arithmetic);
  EXPECT_LE(plan_vs_reference(g, r.plan), 5e-3);
  for (const auto& k : r.plan.kernels) {
    if (k.kind == KernelKind::Softmax) {
      EXPECT_EQ(k.storage, DType::F32);
      EXPECT_EQ(k.fp32_reason, "softmax logits");
      EXPECT_EQ(r.plan.bindings[k.operands[0].index].dtype, DType::F32);  // the logits
    }
    if (k.name == "c") {
      EXPECT_EQ(k.storage, DType::F16);
      EXPECT_EQ(r.plan.weight_refs[k.operands[1].index].dtype, DType::F16);
      EXPECT_EQ(r.plan.weight_refs[k.operands[2].index].dtype, DType::F32);  // bias
    }
    EXPECT_EQ(k.accumulate, DType::F32);
  }
  for (const auto& io : r.plan.outputs) EXPECT_EQ(r.plan.bindings[io.binding].dtype, DType::F32);
  CompileOptions keep = o;
  keep.fp32_nodes = {"bn"};  // folded into conv 'c': the kernel computing it stays FP32
  const auto k32 = compile(g, keep);
  for (const auto& k : k32.plan.kernels)
    if (k.name == "c") {
      EXPECT_EQ(k.storage, DType::F32);
      EXPECT_EQ(k.fp32_reason, "--fp32-node");
      EXPECT_EQ(k32.plan.weight_refs[k.operands[1].index].dtype, DType::F32);
    }
  keep.fp32_nodes = {"no.such.node"};
  EXPECT_THROW(compile(g, keep), Error);
}

TEST(Lowering, MemoryPlanReusesAndNeverOverlapsLiveBuffers) {
  G b;
  b.g.add_input("x", {1, 8, 16, 16});
  std::string y = "x";
  for (int i = 0; i < 8; ++i) y = b.op(OpType::Relu, "r" + std::to_string(i), {b.conv("c" + std::to_string(i), y, 8, 8, 3)});
  b.g.add_output(y);
  const auto r = compile(b.g, packed());
  EXPECT_LE(plan_vs_reference(b.g, r.plan), 1e-5);
  const auto& m = r.plan.memory;
  EXPECT_LT(m.arena_bytes * 3, m.no_reuse_bytes);
  for (size_t i = 0; i < m.buffers.size(); ++i) {
    EXPECT_EQ(m.buffers[i].offset % m.alignment, 0u);
    for (size_t j = i + 1; j < m.buffers.size(); ++j) {
      const auto &a = m.buffers[i], &c = m.buffers[j];
      const bool live_together = !(a.last_kernel < c.first_kernel || c.last_kernel < a.first_kernel);
      const bool overlap = a.offset < c.offset + c.size && c.offset < a.offset + a.size;
      EXPECT_FALSE(live_together && overlap) << i << " " << j;
    }
  }
  CompileOptions o = packed();
  o.memory_reuse = false;
  const auto nr = compile(b.g, o);
  EXPECT_EQ(nr.plan.memory.arena_bytes, nr.plan.memory.no_reuse_bytes);
  EXPECT_LE(plan_vs_reference(b.g, nr.plan), 1e-5);
}

TEST(Lowering, ReshapesAreViewsAndNonDenseReshapesCopies) {
  G b;
  b.g.add_input("x", {1, 4, 3, 5});
  std::string t = b.g.add_node(OpType::Transpose, "t", {"x"}, {{"perm", std::vector<int64_t>{0, 2, 1, 3}}});
  std::string y = b.reshape("flat", t, {1, 60});
  b.g.add_output(b.op(OpType::Sigmoid, "s", {y}));
  const auto r = compile(b.g, packed());
  EXPECT_LE(plan_vs_reference(b.g, r.plan), 1e-5);
  EXPECT_EQ(r.summary.kernels_by_kind.count("Copy"), 0u);  // reshape of a dense plain tensor: a view
  EXPECT_GE(r.summary.views, 1);
}

TEST(Lowering, FusedBlocksRunThroughThePlan) {
  // SE + residual MobileNet block in packed layout and fp16
  G b;
  b.g.add_input("x", {1, 16, 6, 6});
  std::string y = b.op(OpType::HardSwish, "e.act", {b.bn("e.bn", b.conv("e", "x", 16, 32, 1, 1, 1, false), 32)});
  y = b.op(OpType::HardSwish, "d.act", {b.bn("d.bn", b.conv("d", y, 32, 32, 3, 1, 32, false), 32)});
  std::string s = b.op(OpType::GlobalAveragePool, "se.pool", {y});
  s = b.op(OpType::Relu, "se.relu", {b.conv("se.fc1", s, 32, 8, 1)});
  s = b.op(OpType::HardSigmoid, "se.gate", {b.conv("se.fc2", s, 8, 32, 1)}, {{"alpha", 1.f / 6.f}, {"beta", 0.5f}});
  y = b.op(OpType::Mul, "se.scale", {s, y});
  y = b.bn("p.bn", b.conv("p", y, 32, 16, 1, 1, 1, false), 16);
  b.g.add_output(b.op(OpType::Add, "res", {"x", y}));
  ir::verify(b.g);
  const auto r = compile(b.g, packed());
  EXPECT_EQ(r.summary.kernels_by_kind.at("SqueezeExcite"), 1);
  EXPECT_EQ(r.plan.kernels.size(), 4u + 2u);  // e, d, SE, p(+residual) and two reorders
  EXPECT_LE(plan_vs_reference(b.g, r.plan), 1e-5);
  CompileOptions o = packed();
  o.fp16 = true;
  EXPECT_LE(plan_vs_reference(b.g, compile(b.g, o).plan), 1e-2);
}

}  // namespace
}  // namespace vilrt::testing
