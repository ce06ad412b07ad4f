// plan::verify: compiled plans are accepted; each kind of corruption that once got past it (and
// crashed or silently misbehaved in a backend) is refused with a message naming the kernel or
// binding and the field. Engine::create refuses plans over EngineOptions::max_memory_bytes.
#include <gtest/gtest.h>

#include "seed_graphs.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::testing {
namespace {

plan::Plan compiled(const ir::Graph& g, bool fp16 = false, plan::Backend backend = plan::Backend::Cpu) {
  compiler::CompileOptions o;
  o.fp16 = fp16;
  o.backend = backend;
  return compiler::compile(g, o).plan;
}

// The verify() message for p ("" when accepted).
std::string refusal(const plan::Plan& p) {
  try {
    plan::verify(p);
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::InvalidModel);
    return e.what();
  }
  return "";
}

size_t kernel_of(const plan::Plan& p, plan::KernelKind kind) {
  for (size_t k = 0; k < p.kernels.size(); ++k)
    if (p.kernels[k].kind == kind) return k;
  ADD_FAILURE() << "no kernel of kind " << plan::kernel_kind_name(kind);
  return 0;
}

void refused_with(const plan::Plan& p, std::initializer_list<const char*> parts) {
  const std::string e = refusal(p);
  ASSERT_FALSE(e.empty()) << "accepted";
  for (const char* s : parts) EXPECT_NE(e.find(s), std::string::npos) << "'" << s << "' not in: " << e;
}

// (a macro so that a failure reports the line of the case)
#define expect_refused(p, ...)          \
  do {                                  \
    SCOPED_TRACE("refusal case");       \
    refused_with(p, __VA_ARGS__);       \
  } while (0)

TEST(PlanVerify, CompiledPlansAreAcceptedAndRun) {
  for (const auto& g : {seed_conv_relu(), seed_attention(), seed_data_movement()})
    for (const bool fp16 : {false, true})
      for (const auto be : {plan::Backend::Cpu, plan::Backend::Vulkan}) {
        const plan::Plan p = compiled(g, fp16, be);
        EXPECT_EQ(refusal(p), "") << g.name;
        EXPECT_EQ(refusal(plan::deserialize(plan::serialize(p))), "") << g.name;
        if (!fp16) EXPECT_LE(plan_vs_reference(g, p), 1e-4) << g.name;
      }
}

TEST(PlanVerify, HugeOrOverflowingShapesAreRefused) {
  const plan::Plan good = compiled(seed_conv_relu());
  plan::Plan p = good;
  const uint32_t b = p.kernels[0].outputs[0];
  p.bindings[b].shape[0] = 72057594037927937;  // 1x.. with bit 56 flipped
  expect_refused(p, {"binding", p.bindings[b].name.c_str(), "shape dim 0"});
  p = good;
  p.bindings[b].shape[1] = 0;
  expect_refused(p, {"shape dim 1 = 0"});
  p = good;
  p.bindings[b].strides[0] = int64_t(1) << 62;
  expect_refused(p, {"stride 0"});
  p = good;
  p.bindings[b].offset = ~uint64_t(0) - 3;  // offset + extent wraps
  expect_refused(p, {"outside the arena"});
  p = good;
  p.memory.arena_bytes = uint64_t(1) << 50;
  expect_refused(p, {"arena_bytes", "exceeds the limit"});
  p = good;
  p.weight_refs[0].shape = {int64_t(1) << 40, int64_t(1) << 40};
  expect_refused(p, {"weight 0", "shape dim 0"});
}

TEST(PlanVerify, AttributeCountsAndRangesAreChecked) {
  {
    plan::Plan p = compiled(seed_conv_relu());
    const size_t k = kernel_of(p, plan::KernelKind::Conv2d);
    p.kernels[k].attrs["pads"] = std::vector<int64_t>{};
    expect_refused(p, {"kernel", p.kernels[k].name.c_str(), "(Conv2d)", "attribute 'pads' has 0 values, expected 4"});
    p.kernels[k].attrs["pads"] = std::vector<int64_t>{1, 1, 1, int64_t(1) << 40};
    expect_refused(p, {"attribute 'pads' value"});
  }
  {
    plan::Plan p = compiled(seed_conv_relu());
    const size_t k = kernel_of(p, plan::KernelKind::ConvDepthwise);
    p.kernels[k].attrs["group"] = int64_t(3);  // does not divide 8 channels
    expect_refused(p, {"(ConvDepthwise)", "group"});
  }
  {
    plan::Plan p = compiled(seed_attention());
    const size_t k = kernel_of(p, plan::KernelKind::LayerNorm);
    p.kernels[k].attrs["axis"] = int64_t(9);
    expect_refused(p, {"(LayerNorm)", "attribute 'axis' = 9 is out of range"});
  }
  {
    plan::Plan p = compiled(seed_attention());
    const size_t k = kernel_of(p, plan::KernelKind::Softmax);
    p.kernels[k].attrs["axis"] = int64_t(9);
    expect_refused(p, {"(Softmax)", "attribute 'axis' = 9 is out of range"});
  }
  {
    plan::Plan p = compiled(seed_attention());
    const size_t k = kernel_of(p, plan::KernelKind::Transpose);
    p.kernels[k].attrs["perm"] = std::vector<int64_t>{0, 1, 1};
    expect_refused(p, {"(Transpose)", "perm"});
  }
  {
    plan::Plan p = compiled(seed_data_movement());
    const size_t k = kernel_of(p, plan::KernelKind::Resize);
    for (float s : {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN(), 1e9f, -2.f}) {
      p.kernels[k].attrs["scales"] = std::vector<float>{1, 1, s, 2};
      expect_refused(p, {"(Resize)", "scales"});
    }
  }
  {
    plan::Plan p = compiled(seed_data_movement());
    const size_t k = kernel_of(p, plan::KernelKind::Slice);
    p.kernels[k].attrs["steps"] = std::vector<int64_t>{0, 1};
    expect_refused(p, {"(Slice)", "steps"});
    p.kernels[k].attrs["steps"] = std::vector<int64_t>{1, 1};
    p.kernels[k].attrs["ends"] = std::vector<int64_t>{4, 7};  // output shape no longer matches
    expect_refused(p, {"(Slice)", "output binding"});
  }
  {
    plan::Plan p = compiled(seed_data_movement());
    const size_t k = kernel_of(p, plan::KernelKind::ReduceMean);
    p.kernels[k].attrs["axes"] = std::vector<int64_t>{-7};
    expect_refused(p, {"(ReduceMean)", "axes"});
    p.kernels[k].attrs.erase("axes");
    p.kernels[k].attrs["bogus"] = int64_t(1);
    expect_refused(p, {"attribute 'bogus' is not an attribute of ReduceMean"});
  }
}

TEST(PlanVerify, TypedConvFieldsMustAgreeWithTheAttributes) {
  const plan::Plan good = compiled(seed_conv_relu());
  const size_t k = kernel_of(good, plan::KernelKind::Conv2d);
  auto with = [&](auto edit) {
    plan::Plan p = good;
    edit(p.kernels[k]);
    return p;
  };
  expect_refused(with([](plan::Kernel& kn) { kn.conv.kernel_h = kn.conv.kernel_w = 99; }), {"conv.kernel_h = 99"});
  expect_refused(with([](plan::Kernel& kn) { kn.conv.stride_h = 64; }), {"conv.stride_h = 64"});
  expect_refused(with([](plan::Kernel& kn) { kn.conv.groups = 3; }), {"conv.groups = 3"});
  expect_refused(with([](plan::Kernel& kn) { kn.epilogue.activation = plan::Activation::Gelu; }), {"epilogue.activation"});
  expect_refused(with([](plan::Kernel& kn) { kn.epilogue.has_residual = true; }), {"has_residual"});
  expect_refused(with([](plan::Kernel& kn) { kn.kind = plan::KernelKind::ConvPointwise; }), {"kind disagrees", "Conv2d"});
  expect_refused(with([](plan::Kernel& kn) { kn.spec_constants.back().value ^= 1; }), {"spec_constants"});
  expect_refused(with([](plan::Kernel& kn) { kn.dispatch[0] = 1u << 30; }), {"dispatch"});
  expect_refused(with([](plan::Kernel& kn) { kn.workgroup = {1024, 1024, 64}; }), {"workgroup"});
  plan::Plan p = compiled(seed_data_movement());
  const size_t resize = kernel_of(p, plan::KernelKind::Resize);
  p.kernels[resize].epilogue.activation = plan::Activation::Relu;
  expect_refused(p, {"(Resize)", "epilogue fields on a kernel that is not a conv"});
}

TEST(PlanVerify, DataflowIsChecked) {
  const plan::Plan good = compiled(seed_data_movement());
  ASSERT_GE(good.kernels.size(), 4u);
  plan::Plan p = good;
  p.kernels.erase(p.kernels.begin());  // also leaves buffers live past the last kernel
  expect_refused(p, {"semantic check failed"});
  p = good;
  p.kernels.erase(p.kernels.begin());
  for (auto& b : p.memory.buffers) {
    b.first_kernel = std::max(-1, b.first_kernel - 1);
    b.last_kernel = std::max(b.first_kernel, b.last_kernel - 1);
  }
  expect_refused(p, {"before any kernel writes"});
  p = good;
  std::reverse(p.kernels.begin(), p.kernels.end());
  expect_refused(p, {"before any kernel writes"});
  p = good;
  std::swap(p.kernels[1], p.kernels[2]);
  EXPECT_NE(refusal(p), "");
  p = good;
  p.kernels.back().operands.clear();
  expect_refused(p, {"0 operands"});
  p = good;
  const uint32_t x = p.inputs[0].binding;
  size_t same = p.kernels.size();
  for (size_t k = 0; k < p.kernels.size() && same == p.kernels.size(); ++k)
    if (p.bindings[p.kernels[k].outputs[0]].shape == p.bindings[x].shape && p.bindings[p.kernels[k].outputs[0]].dtype == p.bindings[x].dtype) same = k;
  ASSERT_LT(same, p.kernels.size());
  p.kernels[same].outputs[0] = x;
  expect_refused(p, {"writes binding", "graph input"});
  p = good;  // two buffers live at once made to share arena bytes
  ASSERT_GE(p.memory.buffers.size(), 2u);
  const plan::Buffer& in_buf = p.memory.buffers[size_t(p.bindings[p.inputs[0].binding].buffer)];
  const uint32_t out0 = p.kernels[0].outputs[0];
  const int64_t delta = int64_t(in_buf.offset) - int64_t(p.memory.buffers[size_t(p.bindings[out0].buffer)].offset);
  for (auto& b : p.bindings)
    if (b.buffer == p.bindings[out0].buffer) b.offset = uint64_t(int64_t(b.offset) + delta);
  p.memory.buffers[size_t(p.bindings[out0].buffer)].offset = in_buf.offset;
  expect_refused(p, {"overlap in the arena while both are live"});
  p = good;
  p.bindings[0].view_of = 1;
  p.bindings[1].view_of = 0;
  EXPECT_NE(refusal(p), "");
}

TEST(PlanVerify, ReadsAndWritesStayInsideLiveRanges) {
  plan::Plan p = compiled(seed_conv_relu());
  const uint32_t out0 = p.kernels[0].outputs[0];
  p.memory.buffers[size_t(p.bindings[out0].buffer)].first_kernel = 1;
  expect_refused(p, {"writes binding", "outside the live range"});
}

TEST(EngineMemoryBudget, PlansOverTheBudgetAreRefused) {
  const plan::Plan p = compiled(seed_conv_relu());
  rt::EngineOptions o;
  o.backend = "cpu";
  o.log_config = false;
  o.max_memory_bytes = 1024;
  try {
    rt::Engine::create(p, o);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("max_memory_bytes = 1024"), std::string::npos) << e.what();
  }
  o.max_memory_bytes = 0;  // no limit
  EXPECT_NO_THROW(rt::Engine::create(p, o));
  o.max_memory_bytes = rt::EngineOptions{}.max_memory_bytes;
  EXPECT_NO_THROW(rt::Engine::create(p, o));
}

}  // namespace
}  // namespace vilrt::testing
