// The global-query attention of LiteViLNet written out as an independent export leaves it (nothing
// fused: GAP -> Flatten -> Linear q or ReduceMean -> MatMul + Add, 1x1 conv K / V + Reshape, MatMul,
// scale, Softmax, Transpose, MatMul with V on either side, Reshape, broadcast Add), compiled to a plan and run under FallbackPolicy::Strict on the
// CPU backend (every kernel on a fast path: none on the reference fallback) and on Vulkan (FP32 and
// FP16; every kernel on the device), at 12x20 and at LiteViLNet's 384x1248 attention size (192x624 =
// 119,808 positions), against the reference executor on the source graph.
// Tolerances (normwise relative, max|got - ref| / max|ref|): FP32 1e-4; FP16 storage 1e-2 (every
// intermediate rounded to FP16, softmax weights of ~1e-5 among them).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <map>

#include "vilrt/compiler/compile.h"
#include "vilrt/cpu/cpu_backend.h"
#include "vilrt/error.h"
#include "vilrt/reference/executor.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

using ir::OpType;

Tensor rnd(const Shape& s, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  Tensor t(s);
  fill_uniform(t, seed, lo, hi);
  return t;
}

// y = x + reshape(softmax(s * q K) V^T), K / V = 1x1 conv of x + Reshape, in two writings:
//   form 0: q = Gemm(Flatten(GAP(x))), out = MatMul(attn, Transpose(V));
//   form 1: q = MatMul(ReduceMean(x, keepdims 0), Wq^T) + bq, out = MatMul(V, Transpose(attn)).
ir::Graph attention_graph(int64_t C, int64_t H, int64_t W, int form) {
  ir::Graph g;
  g.name = fmt::format("unfused_attention{}_{}x{}x{}", form, C, H, W);
  g.add_input("x", {1, C, H, W});
  const int64_t N = H * W;
  g.add_weight("wq", rnd({C, C}, 1, -0.5f, 0.5f));
  g.add_weight("bq", rnd({C}, 2));
  g.add_weight("wk", rnd({C, C, 1, 1}, 3, -0.5f, 0.5f));
  g.add_weight("bk", rnd({C}, 4));
  g.add_weight("wv", rnd({C, C, 1, 1}, 5, -0.5f, 0.5f));
  g.add_weight("bv", rnd({C}, 6));
  Tensor scale({1});
  scale.data[0] = 1.f / std::sqrt(float(C));
  g.add_weight("scale", scale);
  const ir::Attrs conv{{"kernel_shape", std::vector<int64_t>{1, 1}}};
  if (form == 0) {
    g.add_node(OpType::GlobalAveragePool, "gap", {"x"});
    g.add_node(OpType::Flatten, "flat", {"gap"}, {{"axis", int64_t(1)}});
    g.add_node(OpType::Gemm, "q", {"flat", "wq", "bq"}, {{"transB", int64_t(1)}});
  } else {
    Tensor wqt({C, C});  // Wq^T, as a MatMul-written Linear stores it
    const Tensor& wq = g.weights.at("wq");
    for (int64_t i = 0; i < C; ++i)
      for (int64_t j = 0; j < C; ++j) wqt.data[size_t(i * C + j)] = wq.data[size_t(j * C + i)];
    g.add_weight("wqt", wqt);
    g.add_node(OpType::ReduceMean, "mean", {"x"}, {{"axes", std::vector<int64_t>{2, 3}}, {"keepdims", int64_t(0)}});
    g.add_node(OpType::MatMul, "qm", {"mean", "wqt"});
    g.add_node(OpType::Add, "q", {"qm", "bq"});
  }
  g.add_node(OpType::Reshape, "q3", {"q"}, {{"shape", std::vector<int64_t>{1, 1, C}}});
  g.add_node(OpType::Conv, "k", {"x", "wk", "bk"}, conv);
  g.add_node(OpType::Reshape, "kf", {"k"}, {{"shape", std::vector<int64_t>{1, C, N}}});
  g.add_node(OpType::Conv, "v", {"x", "wv", "bv"}, conv);
  g.add_node(OpType::Reshape, "vf", {"v"}, {{"shape", std::vector<int64_t>{1, C, N}}});
  g.add_node(OpType::MatMul, "scores", {"q3", "kf"});
  g.add_node(OpType::Mul, "scaled", {"scores", "scale"});
  g.add_node(OpType::Softmax, "attn", {"scaled"}, {{"axis", int64_t(-1)}});
  if (form == 0) {
    g.add_node(OpType::Transpose, "vt", {"vf"}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
    g.add_node(OpType::MatMul, "ctx", {"attn", "vt"});
  } else {
    g.add_node(OpType::Transpose, "attn_t", {"attn"}, {{"perm", std::vector<int64_t>{0, 2, 1}}});
    g.add_node(OpType::MatMul, "ctx", {"vf", "attn_t"});
  }
  g.add_node(OpType::Reshape, "ctx4", {"ctx"}, {{"shape", std::vector<int64_t>{1, C, 1, 1}}});
  g.add_node(OpType::Add, "y", {"x", "ctx4"});
  g.add_output("y");
  ir::verify(g);
  return g;
}

// Every fusion off: the plan keeps the generic kernels an unrecognised export leaves.
compiler::CompileOptions unfused(plan::Backend b, bool fp16) {
  compiler::CompileOptions co;
  co.backend = b;
  co.fp16 = fp16;
  co.disable_passes = {"equivalent-forms", "squeeze-excite", "eca", "coord-attention", "global-query-attention", "gate-blend", "conv-epilogue"};
  return co;
}

double rel_error(std::span<const float> got, const Tensor& ref) {
  if (got.size() != ref.data.size()) return INFINITY;
  double e = 0, m = 1e-30;
  for (size_t i = 0; i < got.size(); ++i) {
    const double d = std::fabs(double(got[i]) - double(ref.data[i]));
    e = std::isfinite(d) ? std::max(e, d) : INFINITY;
    m = std::max(m, double(std::fabs(ref.data[i])));
  }
  return e / m;
}

struct Size {
  int64_t C, H, W;
};
const Size kSizes[] = {{13, 12, 20}, {13, 192, 624}};

void run_form(const Size& s, int form, const char* backend, bool fp16, double bound) {
  const ir::Graph g = attention_graph(s.C, s.H, s.W, form);
  const Tensor x = rnd({1, s.C, s.H, s.W}, 7, -2.f, 2.f);
  const Tensor want = ref::Executor(g).run({{"x", x}}).at("y");
  const auto res = compiler::compile(g, unfused(std::string(backend) == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu, fp16));
  // (form 1's Transpose of a [1, 1, N] tensor is a reshape after the passes)
  for (const char* kind : {"MatMul", "Softmax", form == 0 ? "Transpose" : "MatMul"})
    EXPECT_GT(res.summary.kernels_by_kind.count(kind), 0u) << "form " << form << ": the plan should keep the generic " << kind;
  EXPECT_EQ(res.summary.kernels_by_kind.count("GlobalQueryAttention"), 0u);
  rt::EngineOptions eo;
  eo.backend = backend;
  eo.threads = 2;
  eo.fallback = rt::FallbackPolicy::Strict;
  eo.log_config = false;
  std::shared_ptr<const rt::Engine> e;
  try {
    e = rt::Engine::create(res.plan, eo);
  } catch (const Error& err) {
    if (std::string(backend) == "vulkan" && err.category() == ErrorCategory::Device) GTEST_SKIP() << "no Vulkan device: " << err.what();
    throw;
  }
  const std::string what = fmt::format("form {} {} {} {}x{}x{}", form, backend, fp16 ? "fp16" : "fp32", s.C, s.H, s.W);
  EXPECT_TRUE(e->fallback_kernels().empty()) << what;
  // the CPU: what each kernel ran (no reference fallback)
  if (std::string(backend) == "cpu") {
    rt::BackendOptions bo;
    bo.threads = eo.threads;
    bo.cpu = eo.cpu;
    const plan::Plan& pl = e->plan();
    const auto seg = cpu::make_backend()->prepare(pl, 0, uint32_t(pl.kernels.size()), {}, bo);
    for (const auto& ki : cpu::kernel_impls(*seg))
      EXPECT_NE(ki.impl, "reference") << what << ": kernel " << ki.kernel << " '" << pl.kernels[ki.kernel].name << "' ("
                                      << plan::kernel_kind_name(pl.kernels[ki.kernel].kind) << ") ran the reference fallback: " << ki.fallback;
    EXPECT_NE(e->describe().find("(0 on the reference fallback"), std::string::npos) << e->describe();
  }
  auto ctx = e->create_context();
  ctx->set_input("x", rt::ConstTensorView(x));
  ctx->run();
  const double err = rel_error(ctx->output("y"), want);
  EXPECT_LE(err, bound) << what << ": normwise relative error " << err << "; " << e->describe();
}

void run_case(const Size& s, const char* backend, bool fp16, double bound) {
  for (int form = 0; form < 2; ++form) run_form(s, form, backend, fp16, bound);
}

// Generic forms other exports write, one graph: softmax over a middle axis, a rank-4 batched MatMul,
// a MatMul against a weight with a broadcast batch, a rank-1 operand; on the CPU every kernel on a
// fast path, FP32 and FP16 storage.
TEST(UnfusedAttention, CpuGenericFormsRunFastPaths) {
  ir::Graph g;
  g.name = "generic_forms";
  g.add_input("s", {2, 37, 5});
  g.add_input("a", {2, 3, 4, 5});
  g.add_input("b", {2, 3, 5, 6});
  g.add_weight("w", rnd({5, 7}, 11));
  g.add_weight("v", rnd({5}, 12));
  g.add_node(OpType::Softmax, "sm", {"s"}, {{"axis", int64_t(1)}});
  g.add_node(OpType::MatMul, "mm4", {"a", "b"});
  g.add_node(OpType::MatMul, "mmw", {"a", "w"});
  g.add_node(OpType::MatMul, "mmv", {"a", "v"});
  for (const char* o : {"sm", "mm4", "mmw", "mmv"}) g.add_output(o);
  ir::verify(g);
  const std::map<std::string, Tensor> feeds{{"s", rnd({2, 37, 5}, 13, -3.f, 3.f)}, {"a", rnd({2, 3, 4, 5}, 14)}, {"b", rnd({2, 3, 5, 6}, 15)}};
  const auto want = ref::Executor(g).run(feeds);
  for (const bool fp16 : {false, true}) {
    compiler::CompileOptions co = unfused(plan::Backend::Cpu, fp16);
    co.concat_elimination = false;
    const auto res = compiler::compile(g, co);
    rt::EngineOptions eo;
    eo.backend = "cpu";
    eo.threads = 2;
    eo.fallback = rt::FallbackPolicy::Strict;
    eo.log_config = false;
    auto e = rt::Engine::create(res.plan, eo);
    rt::BackendOptions bo;
    bo.threads = eo.threads;
    const plan::Plan& pl = e->plan();
    const auto seg = cpu::make_backend()->prepare(pl, 0, uint32_t(pl.kernels.size()), {}, bo);
    for (const auto& ki : cpu::kernel_impls(*seg))
      EXPECT_NE(ki.impl, "reference") << (fp16 ? "fp16" : "fp32") << " kernel " << ki.kernel << " '" << pl.kernels[ki.kernel].name << "' ("
                                      << plan::kernel_kind_name(pl.kernels[ki.kernel].kind) << ") ran the reference fallback: " << ki.fallback;
    auto ctx = e->create_context();
    for (const auto& [name, t] : feeds) ctx->set_input(name, rt::ConstTensorView(t));
    ctx->run();
    for (const char* o : {"sm", "mm4", "mmw", "mmv"}) {
      const double err = rel_error(ctx->output(o), want.at(o));
      EXPECT_LE(err, fp16 ? 1e-2 : 1e-4) << o << (fp16 ? " fp16" : " fp32") << ": normwise relative error " << err;
    }
  }
}

TEST(UnfusedAttention, CpuStrictNoReferenceFallback) {
  for (const Size& s : kSizes) run_case(s, "cpu", false, 1e-4);
}

TEST(UnfusedAttention, CpuStrictFp16Storage) {
  for (const Size& s : kSizes) run_case(s, "cpu", true, 1e-2);
}

#if defined(VILRT_TEST_HAVE_VULKAN)
TEST(UnfusedAttention, VulkanStrictFp32) {
  for (const Size& s : kSizes) run_case(s, "vulkan", false, 1e-4);
}

TEST(UnfusedAttention, VulkanStrictFp16) {
  for (const Size& s : kSizes) run_case(s, "vulkan", true, 1e-2);
}
#endif

}  // namespace
}  // namespace vilrt
