// Engine / ExecutionContext behaviour on a compiled LiteViLNet (64x96): life cycle and ownership,
// the three ways to give inputs, zero-copy outputs, two contexts in two threads, clear errors for
// wrong names / shapes / dtypes / unset inputs, backend choice with fallback or strict refusal,
// plan files, profile records that add up, the per-backend CPU-fallback report (`vilrt inspect`) and
// the plan hash.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/models/litevilnet.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/runtime/fallback.h"
#include "vilrt/runtime/host_memory.h"
#include "vilrt/runtime/registry.h"

namespace vilrt {
namespace {

plan::Plan litevilnet_plan(int64_t h, int64_t w) {
  models::LiteViLNetOptions o;
  o.height = h;
  o.width = w;
  o.seed = 5;
  compiler::CompileOptions co;
  co.layout = compiler::LayoutPolicy::Plain;
  return compiler::compile(models::build_litevilnet(o), co).plan;
}

const plan::Plan& small_plan() {
  static const plan::Plan p = litevilnet_plan(64, 96);
  return p;
}

rt::EngineOptions cpu_opts(int threads = 2) {
  rt::EngineOptions o;
  o.backend = "cpu";
  o.threads = threads;
  o.log_config = false;
  return o;
}

std::vector<Tensor> inputs_for(const rt::Engine& e, uint64_t seed) {
  std::vector<Tensor> v;
  for (const auto& i : e.inputs()) {
    Tensor t(i.shape);
    fill_uniform(t, seed++, -1.f, 1.f);
    v.push_back(std::move(t));
  }
  return v;
}

std::vector<float> run_once(rt::ExecutionContext& c, const std::vector<Tensor>& in) {
  for (size_t i = 0; i < in.size(); ++i) c.set_input(c.engine().inputs()[i].name, rt::ConstTensorView(in[i]));
  c.run();
  const auto s = c.output("logits");
  return {s.begin(), s.end()};
}

template <typename F>
std::string error_of(F f, ErrorCategory* cat = nullptr) {
  try {
    f();
  } catch (const Error& e) {
    if (cat) *cat = e.category();
    return e.message();
  }
  return "<no error>";
}

TEST(Engine, DescribesItsPlanAndIo) {
  auto e = rt::Engine::create(small_plan(), cpu_opts());
  ASSERT_EQ(e->inputs().size(), 2u);
  EXPECT_EQ(e->inputs()[0].name, "rgb");
  EXPECT_EQ(e->inputs()[1].shape, (Shape{1, 3, 64, 96}));
  EXPECT_EQ(e->outputs().at(0).name, "logits");
  EXPECT_EQ(e->primary_backend(), "cpu");
  EXPECT_EQ(e->segments().size(), 1u);
  EXPECT_GT(e->weight_bytes(), 0u);
  EXPECT_GT(e->arena_bytes(), 0u);
  EXPECT_NE(e->describe().find("cpu"), std::string::npos);
  EXPECT_EQ(e->input_index("geo"), 1u);
  EXPECT_TRUE(e->fallback_note().empty());
}

TEST(Engine, ContextKeepsTheEngineAliveAndRunsRepeatably) {
  auto e = rt::Engine::create(small_plan(), cpu_opts());
  auto ctx = e->create_context();
  const auto in = inputs_for(*e, 3);
  e.reset();  // the context holds its own reference
  const auto a = run_once(*ctx, in);
  const auto b = run_once(*ctx, in);
  EXPECT_EQ(a, b);
  bool finite = true;
  for (float v : a) finite &= std::isfinite(v);
  EXPECT_TRUE(finite);
}

TEST(Engine, InputViewsCopiesAndOwnBuffersAgree) {
  auto e = rt::Engine::create(small_plan(), cpu_opts());
  auto ctx = e->create_context();
  const auto in = inputs_for(*e, 4);
  const auto zero_copy = run_once(*ctx, in);
  for (size_t i = 0; i < in.size(); ++i) ctx->copy_input(e->inputs()[i].name, rt::ConstTensorView(in[i]));
  ctx->run();
  const auto s1 = ctx->output("logits");
  EXPECT_EQ(std::vector<float>(s1.begin(), s1.end()), zero_copy);
  for (size_t i = 0; i < in.size(); ++i) {
    auto buf = ctx->input_buffer(e->inputs()[i].name);
    std::copy(in[i].data.begin(), in[i].data.end(), buf.begin());
  }
  Tensor out(e->outputs()[0].shape);
  ctx->set_output("logits", rt::TensorView(out));
  ctx->run();
  EXPECT_EQ(out.data, zero_copy);                       // written in place
  EXPECT_EQ(ctx->output("logits").data(), out.ptr());  // output() points at the caller's memory
}

TEST(Engine, TwoContextsInTwoThreadsMatchOneContext) {
  auto e = rt::Engine::create(small_plan(), cpu_opts(2));
  const auto in_a = inputs_for(*e, 10), in_b = inputs_for(*e, 20);
  auto solo = e->create_context();
  const auto want_a = run_once(*solo, in_a), want_b = run_once(*solo, in_b);
  std::vector<float> got_a, got_b;
  bool same_a = true, same_b = true;
  std::thread ta([&] {
    auto c = e->create_context();
    for (int i = 0; i < 4; ++i) same_a &= (got_a = run_once(*c, in_a)) == want_a;
  });
  std::thread tb([&] {
    auto c = e->create_context();
    for (int i = 0; i < 4; ++i) same_b &= (got_b = run_once(*c, in_b)) == want_b;
  });
  ta.join();
  tb.join();
  EXPECT_TRUE(same_a);
  EXPECT_TRUE(same_b);
  EXPECT_NE(want_a, want_b);
}

TEST(Engine, ThreadCountsAndIsaLevelsAgree) {
  const auto base_e = rt::Engine::create(small_plan(), cpu_opts(1));
  auto c0 = base_e->create_context();
  const auto in = inputs_for(*base_e, 30);
  const auto want = run_once(*c0, in);
  for (rt::CpuIsa isa : {rt::CpuIsa::Scalar, rt::CpuIsa::Auto}) {
    auto o = cpu_opts(3);
    o.cpu.isa = isa;
    auto e = rt::Engine::create(small_plan(), o);
    auto c = e->create_context();
    const auto got = run_once(*c, in);
    double d = 0;
    for (size_t i = 0; i < got.size(); ++i) d = std::max(d, double(std::fabs(got[i] - want[i])));
    EXPECT_LT(d, 1e-4) << rt::to_string(isa);
  }
}

TEST(HostMemory, LargeBlocksAre2MiBAlignedSmallOnesCacheLineAligned) {
  for (const size_t bytes : {size_t(1), size_t(100), rt::kHugePageBytes - 4, rt::kHugePageBytes, 3 * rt::kHugePageBytes + 12}) {
    for (const bool huge : {false, true}) {
      rt::HostBlock b(rt::host_alloc(bytes, huge));
      ASSERT_TRUE(b) << bytes;
      const auto a = reinterpret_cast<uintptr_t>(b.get());
      EXPECT_EQ(a % 64, 0u) << bytes;
      if (huge && bytes >= rt::kHugePageBytes) EXPECT_EQ(a % rt::kHugePageBytes, 0u) << bytes;
      std::memset(b.get(), 0x5a, bytes);  // the whole request is usable (ASan checks the bound)
    }
  }
}

TEST(Engine, HugePagesOnAndOffGiveTheSameOutput) {
  const plan::Plan p = litevilnet_plan(128, 256);  // an arena that takes the huge-page path (>= 2 MiB)
  ASSERT_GE(p.memory.arena_bytes, rt::kHugePageBytes);
  std::vector<float> outs[2];
  for (const bool huge : {false, true}) {
    auto o = cpu_opts(2);
    o.huge_pages = huge;
    auto e = rt::Engine::create(p, o);
    EXPECT_NE(e->describe().find(huge ? "huge pages advised" : "huge pages off"), std::string::npos) << e->describe();
    auto c = e->create_context();
    outs[huge] = run_once(*c, inputs_for(*e, 40));
  }
  EXPECT_EQ(outs[0], outs[1]);
}

TEST(Engine, WrongInputNameShapeDtypeAndUnsetInputsAreClearErrors) {
  auto e = rt::Engine::create(small_plan(), cpu_opts());
  auto ctx = e->create_context();
  Tensor good({1, 3, 64, 96}), bad({1, 3, 96, 64});
  ErrorCategory cat{};
  std::string m = error_of([&] { ctx->set_input("image", rt::ConstTensorView(good)); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::InvalidArgument);
  EXPECT_NE(m.find("'image' is not an input"), std::string::npos) << m;
  EXPECT_NE(m.find("'rgb' (1x3x64x96)"), std::string::npos) << m;
  m = error_of([&] { ctx->set_input("rgb", rt::ConstTensorView(bad)); }, &cat);
  EXPECT_NE(m.find("shape 1x3x96x64 given, the plan expects 1x3x64x96"), std::string::npos) << m;
  std::vector<uint16_t> half(size_t(numel(good.shape)));
  m = error_of([&] { ctx->set_input("rgb", rt::ConstTensorView(half.data(), good.shape, rt::ElementType::F16)); });
  EXPECT_NE(m.find("dtype f16 given, the plan expects f32"), std::string::npos) << m;
  m = error_of([&] { ctx->set_input("rgb", rt::ConstTensorView(static_cast<const float*>(nullptr), good.shape)); });
  EXPECT_NE(m.find("null data pointer"), std::string::npos) << m;
  ctx->set_input("rgb", rt::ConstTensorView(good));
  m = error_of([&] { ctx->run(); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::InvalidArgument);
  EXPECT_NE(m.find("input 'geo' (1x3x64x96) was never set"), std::string::npos) << m;
  m = error_of([&] { (void)ctx->output("mask"); });
  EXPECT_NE(m.find("'mask' is not an output"), std::string::npos) << m;
  Tensor small_out({1, 1, 32, 48});
  m = error_of([&] { ctx->set_output("logits", rt::TensorView(small_out)); });
  EXPECT_NE(m.find("shape 1x1x32x48 given, the plan expects 1x1x64x96"), std::string::npos) << m;
}

TEST(Engine, BadOptionsAreRefused) {
  auto o = cpu_opts();
  o.backend = "tpu";
  ErrorCategory cat{};
  std::string m = error_of([&] { rt::Engine::create(small_plan(), o); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::InvalidArgument);
  EXPECT_NE(m.find("backend 'tpu' is not in this build"), std::string::npos) << m;
  o = cpu_opts();
  o.threads = -2;
  m = error_of([&] { rt::Engine::create(small_plan(), o); }, &cat);
  EXPECT_NE(m.find("threads = -2"), std::string::npos) << m;
}

TEST(Engine, VulkanPlanWithoutUsableVulkanFallsBackOrRefusesAsOptionsSay) {
  plan::Plan p = small_plan();
  p.backend = plan::Backend::Vulkan;
  const rt::Backend* vk = rt::find_backend("vulkan");
  // Make Vulkan unusable for these engines: point the backend at a loader that does not exist.
  rt::BackendOptions bo;
  bo.vulkan.loader_library = "libvilrt-test-no-such-vulkan.so.1";
  ASSERT_FALSE(vk && vk->availability(bo).available) << "Vulkan still usable: the test cannot simulate its absence";
  auto o = cpu_opts();
  o.backend = "auto";  // the plan's backend
  o.vulkan.loader_library = bo.vulkan.loader_library;
  auto e = rt::Engine::create(p, o);
  EXPECT_EQ(e->primary_backend(), "cpu");
  EXPECT_NE(e->fallback_note().find("vulkan"), std::string::npos) << e->fallback_note();
  auto c = e->create_context();
  EXPECT_FALSE(run_once(*c, inputs_for(*e, 1)).empty());
  o.fallback = rt::FallbackPolicy::Strict;
  ErrorCategory cat{};
  const std::string m = error_of([&] { rt::Engine::create(p, o); }, &cat);
  EXPECT_TRUE(cat == ErrorCategory::Device || cat == ErrorCategory::InvalidArgument) << m;
  EXPECT_NE(m.find("vulkan"), std::string::npos) << m;
}

TEST(Engine, LoadsPlanFilesAndRefusesBadOnes) {
  const auto dir = std::filesystem::temp_directory_path() / "vilrt_test_engine";
  std::filesystem::create_directories(dir);
  const auto file = dir / "small.plan";
  plan::save_plan(small_plan(), file);
  auto e = rt::Engine::load(file, cpu_opts());
  auto mem = rt::Engine::create(small_plan(), cpu_opts());
  EXPECT_EQ(e->plan_hash(), mem->plan_hash());
  auto c1 = e->create_context(), c2 = mem->create_context();
  const auto in = inputs_for(*e, 2);
  EXPECT_EQ(run_once(*c1, in), run_once(*c2, in));
  ErrorCategory cat{};
  std::string m = error_of([&] { rt::Engine::load(dir / "missing.plan", cpu_opts()); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::Io);
  EXPECT_NE(m.find("missing.plan"), std::string::npos) << m;
  {
    std::ofstream f(dir / "junk.plan", std::ios::binary);
    f << "not a plan at all, just some bytes that are long enough to have a header";
  }
  error_of([&] { rt::Engine::load(dir / "junk.plan", cpu_opts()); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::InvalidModel);
  std::filesystem::remove_all(dir);
}

TEST(Engine, ProfileRecordsEveryKernelAndAddsUp) {
  auto e = rt::Engine::create(small_plan(), cpu_opts());
  auto c = e->create_context();
  const auto in = inputs_for(*e, 8);
  run_once(*c, in);
  EXPECT_TRUE(c->profile().kernels.empty());
  c->set_profiling(true);
  run_once(*c, in);
  const auto& pr = c->profile();
  ASSERT_EQ(pr.kernels.size(), e->plan().kernels.size());
  int64_t sum = 0, prev_end = 0;
  for (const auto& k : pr.kernels) {
    EXPECT_GE(k.end_ns, k.start_ns);
    EXPECT_GE(k.start_ns, prev_end);  // in plan order, not overlapping
    prev_end = k.end_ns;
    sum += k.end_ns - k.start_ns;
  }
  EXPECT_LE(sum, pr.run_total_ns);
  EXPECT_GT(pr.run_total_ns, 0);
}

TEST(Engine, PlanHashIsTheContentHashAndSeesEveryChange) {
  const plan::Plan& p = small_plan();
  auto e = rt::Engine::create(p, cpu_opts());
  EXPECT_EQ(e->plan_hash(), plan::content_hash(p));
  EXPECT_EQ(plan::content_hash(plan::deserialize(plan::serialize(p))), plan::content_hash(p));
  plan::Plan w = p;
  w.weights[w.weights.size() / 2] ^= 1;  // one weight bit
  EXPECT_NE(plan::content_hash(w), plan::content_hash(p));
  plan::Plan k = p;
  k.kernels.back().name += "x";  // structure
  EXPECT_NE(plan::content_hash(k), plan::content_hash(p));
  plan::Plan b = p;
  b.backend = plan::Backend::Vulkan;
  EXPECT_NE(plan::content_hash(b), plan::content_hash(p));
}

TEST(Engine, CorruptPlanBytesAreStillRefusedByTheChecksumCheck) {
  auto bytes = plan::serialize(small_plan());
  bytes[bytes.size() - 100] ^= 0x40;
  ErrorCategory cat{};
  const std::string m = error_of([&] { (void)plan::deserialize(bytes, "flipped.plan"); }, &cat);
  EXPECT_EQ(cat, ErrorCategory::InvalidModel);
  EXPECT_NE(m.find("(checksum check)"), std::string::npos) << m;
}

TEST(FallbackReport, CpuRunsEveryKernelAndUnknownNamesAreNotBuilt) {
  const plan::Plan& p = small_plan();
  const auto r = rt::fallback_report(p, "cpu");
  EXPECT_TRUE(r.built);
  ASSERT_TRUE(r.available) << r.unavailable_reason;
  EXPECT_TRUE(r.on_cpu.empty());
  EXPECT_EQ(r.kernels, p.kernels.size());
  const std::string text = rt::format_fallback_report(r);
  EXPECT_NE(text.find(fmt::format("): all {} kernels run on cpu\n", p.kernels.size())), std::string::npos) << text;
  const auto t = rt::fallback_report(p, "tpu");
  EXPECT_FALSE(t.built);
  EXPECT_EQ(rt::format_fallback_report(t), "tpu: not in this build\n");
}

TEST(FallbackReport, AbsentVulkanLoaderIsReportedNotThrown) {
  const plan::Plan& p = small_plan();
#ifdef VILRT_TEST_HAVE_VULKAN
  rt::BackendOptions bo;
  bo.vulkan.loader_library = "libvilrt-test-no-such-vulkan.so.1";
  const auto r = rt::fallback_report(p, "vulkan", bo);
  EXPECT_TRUE(r.built);
  EXPECT_FALSE(r.available);
  EXPECT_TRUE(r.on_cpu.empty());
  EXPECT_NE(r.unavailable_reason.find("libvilrt-test-no-such-vulkan.so.1"), std::string::npos) << r.unavailable_reason;
  EXPECT_EQ(rt::format_fallback_report(r), "vulkan: unavailable (" + r.unavailable_reason + ")\n");
#else
  const auto r = rt::fallback_report(p, "vulkan");
  EXPECT_FALSE(r.built);
  EXPECT_EQ(rt::format_fallback_report(r), "vulkan: not in this build\n");
#endif
}

#ifdef VILRT_TEST_HAVE_VULKAN
TEST(FallbackReport, ForcedKindsAreExactlyTheKernelsTheEngineSendsToTheCpu) {
  const plan::Plan& p = small_plan();
  rt::BackendOptions bo;  // the default loader and device
  bo.vulkan.pipeline_cache_dir = "-";
  const auto base = rt::fallback_report(p, "vulkan", bo);
  if (!base.available) GTEST_SKIP() << "no Vulkan device here: " << base.unavailable_reason;
  const std::vector<plan::KernelKind> forced = {plan::KernelKind::GlobalQueryAttention, plan::KernelKind::Resize};
  bo.vulkan.cpu_kinds = forced;
  const auto r = rt::fallback_report(p, "vulkan", bo);
  ASSERT_TRUE(r.available) << r.unavailable_reason;
  // Exactly the kernels of the forced kinds, plus whatever the device already declined.
  std::vector<uint32_t> want, got;
  size_t n_forced = 0;
  for (uint32_t k = 0; k < p.kernels.size(); ++k) {
    const bool f = std::find(forced.begin(), forced.end(), p.kernels[k].kind) != forced.end();
    n_forced += f;
    bool declined = false;
    for (const auto& b : base.on_cpu) declined |= b.index == k;
    if (f || declined) want.push_back(k);
  }
  ASSERT_GT(n_forced, 0u) << "the plan has no GlobalQueryAttention / Resize kernel";
  std::string text = rt::format_fallback_report(r);
  for (const auto& f : r.on_cpu) {
    got.push_back(f.index);
    EXPECT_EQ(f.name, p.kernels[f.index].name);
    EXPECT_EQ(f.kind, p.kernels[f.index].kind);
    EXPECT_FALSE(f.reason.empty()) << f.name;
    if (std::find(forced.begin(), forced.end(), f.kind) != forced.end())
      EXPECT_NE(f.reason.find("cpu_kinds"), std::string::npos) << f.reason;
    const std::string line = fmt::format("  kernel {} {} ({}): {}\n", f.index, f.name, plan::kernel_kind_name(f.kind), f.reason);
    EXPECT_NE(text.find(line), std::string::npos) << line << "\nnot in:\n" << text;
  }
  EXPECT_EQ(got, want);
  EXPECT_NE(text.find(fmt::format("vulkan ({}): {} of {} kernels on CPU\n", r.device, want.size(), p.kernels.size())), std::string::npos)
      << text;
  // The engine assigns from the same list and names those kernels in its note.
  auto o = cpu_opts();
  o.backend = "vulkan";
  o.vulkan = bo.vulkan;
  auto e = rt::Engine::create(p, o);
  std::vector<uint32_t> engine_cpu, engine_listed;
  for (uint32_t k = 0; k < e->kernel_backend().size(); ++k)
    if (e->kernel_backend()[k] != 0) engine_cpu.push_back(k);
  for (const auto& f : e->fallback_kernels()) engine_listed.push_back(f.index);
  EXPECT_EQ(engine_cpu, want);
  EXPECT_EQ(engine_listed, want);
  EXPECT_NE(e->fallback_note().find(fmt::format("{} '{}' (", want[0], p.kernels[want[0]].name)), std::string::npos) << e->fallback_note();
  // Options are the engine's own: another engine of the process without cpu_kinds runs them on vulkan.
  auto o2 = o;
  o2.vulkan.cpu_kinds.clear();
  auto e2 = rt::Engine::create(p, o2);
  EXPECT_EQ(e2->fallback_kernels().size(), base.on_cpu.size());
}
#endif

}  // namespace
}  // namespace vilrt
