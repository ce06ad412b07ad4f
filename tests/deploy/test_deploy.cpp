// The deployment suite: a LiteViLNet 96x320 plan compiled on the host (x86-64), loaded and run by
// this build's runtime (natively, or the aarch64 lean runtime under qemu-aarch64). Checks: the plan
// loader's errors, byte-identical re-serialization (the plan has no host-specific content), and the
// CPU backend at every ISA level this CPU has against the host's outputs (FP32: max |dlogit| <=
// 1e-5 max |logit|; FP16: the same decision on >= 99.99 % of pixels). The host build writes its
// outputs beside the plans (test WriteHostOutputs).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"
#include "vilrt/plan/plan.h"
#include "vilrt/runtime/engine.h"

namespace vilrt {
namespace {

namespace fs = std::filesystem;
const fs::path kDir = VILRT_DEPLOY_PLAN_DIR;

std::vector<uint8_t> read_bytes(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const fs::path& f, const void* p, size_t n) {
  std::ofstream out(f, std::ios::binary);
  out.write(static_cast<const char*>(p), std::streamsize(n));
  ASSERT_TRUE(out.good()) << f;
}

// Seeded inputs, identical on every host (own LCG: no implementation-defined distribution).
std::map<std::string, Tensor> inputs_for(const plan::Plan& p) {
  std::map<std::string, Tensor> m;
  uint32_t s = 12345u;
  for (const auto& in : p.inputs) {
    Tensor t(in.shape);
    for (float& v : t.data) {
      s = s * 1664525u + 1013904223u;
      v = float(s >> 8) / float(1u << 24) * 2.f - 1.f;
    }
    m.emplace(in.name, std::move(t));
  }
  return m;
}

std::vector<float> run_cpu(const fs::path& plan_file, rt::CpuIsa isa, std::string* describe = nullptr) {
  plan::Plan p = plan::load_plan(plan_file);
  const auto in = inputs_for(p);
  const std::string out = p.outputs.at(0).name;
  rt::EngineOptions eo;
  eo.backend = "cpu";
  eo.threads = VILRT_DEPLOY_THREADS;
  eo.cpu.isa = isa;
  eo.log_config = false;
  auto engine = rt::Engine::create(std::move(p), eo);
  auto ctx = engine->create_context();
  for (const auto& [name, t] : in) ctx->set_input(name, rt::ConstTensorView(t));
  ctx->run();
  if (describe) *describe = engine->describe();
  const auto o = ctx->output(out);
  return {o.begin(), o.end()};
}

double rel_diff(const std::vector<float>& a, const std::vector<float>& r) {
  double d = 0, m = 1e-30;
  for (size_t i = 0; i < r.size(); ++i) {
    d = std::max(d, double(std::fabs(a[i] - r[i])));
    m = std::max(m, double(std::fabs(r[i])));
  }
  return d / m;
}

std::vector<rt::CpuIsa> levels() {
  std::vector<rt::CpuIsa> v;
  for (rt::CpuIsa i : {rt::CpuIsa::Scalar, rt::CpuIsa::Avx2, rt::CpuIsa::Avx512, rt::CpuIsa::Neon, rt::CpuIsa::NeonFp16})
    if (cpu::isa_supported(i)) v.push_back(i);
  return v;
}

const char* kPlans[] = {"lv96x320.plan", "lv96x320_fp16.plan"};

// load_plan(file) must throw Error of `cat` whose message names the file and contains `what`.
void expect_load_error(const fs::path& file, ErrorCategory cat, const std::string& what) {
  try {
    plan::load_plan(file);
    ADD_FAILURE() << file << " loaded; expected: " << what;
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), cat) << file << ": " << e.what();
    EXPECT_NE(e.message().find(file.filename().string()), std::string::npos) << "message does not name the file: " << e.what();
    EXPECT_NE(e.message().find(what), std::string::npos) << "expected '" << what << "' in: " << e.what();
  }
}

TEST(DeployPlanLoader, RejectsMissingTruncatedAndCorruptFiles) {
  const fs::path good = kDir / kPlans[0];
  const auto bytes = read_bytes(good);
  ASSERT_GT(bytes.size(), 1024u) << good;
  const fs::path tmp = fs::temp_directory_path() / ("vilrt_deploy_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  expect_load_error(tmp / "absent.plan", ErrorCategory::Io, "cannot open plan");
  write_bytes(tmp / "trunc.plan", bytes.data(), bytes.size() / 2);
  expect_load_error(tmp / "trunc.plan", ErrorCategory::InvalidModel, "truncated");
  auto bad = bytes;
  bad[0] ^= 0xFF;  // magic
  write_bytes(tmp / "magic.plan", bad.data(), bad.size());
  expect_load_error(tmp / "magic.plan", ErrorCategory::InvalidModel, "magic");
  bad = bytes;
  bad[bytes.size() / 3] ^= 0x5A;  // body: the checksum no longer matches
  write_bytes(tmp / "body.plan", bad.data(), bad.size());
  expect_load_error(tmp / "body.plan", ErrorCategory::InvalidModel, "checksum mismatch");
  fs::remove_all(tmp);
}

// The host's plan, loaded and serialized again by this build, is the file's bytes: serialize() is a
// function of the Plan alone and load_plan keeps every field, so nothing in the file depends on the
// architecture that wrote or reads it (the aarch64 build would write the same plan).
TEST(DeployPlan, ReserializesByteIdentically) {
  for (const char* name : kPlans) {
    const auto bytes = read_bytes(kDir / name);
    ASSERT_GT(bytes.size(), 1024u) << kDir / name;
    const plan::Plan p = plan::load_plan(kDir / name);
    const auto again = plan::serialize(p);
    size_t first = 0;
    while (first < std::min(again.size(), bytes.size()) && again[first] == bytes[first]) ++first;
    EXPECT_EQ(again.size(), bytes.size()) << name;
    EXPECT_EQ(first, bytes.size()) << name << ": first differing byte at offset " << first << " of " << bytes.size();
  }
}

// A small graph with every field the .vgraph writer has: metadata, inputs, outputs and training
// outputs, weights, a training-only node and attributes of each kind. Not verified (serialize
// needs no valid graph), so it stays small and fixed.
ir::Graph every_field_graph() {
  ir::Graph g;
  g.name = "every_field";
  g.producer = "tests/deploy";
  g.metadata = {{"a.key", "a value"}, {"b.key", ""}};
  g.add_input("rgb", {1, 3, 4, 5});
  g.add_input("geo", {1, 2, 4, 5});
  Tensor w({2, 3, 1, 1});
  for (size_t i = 0; i < w.data.size(); ++i) w.data[i] = 0.25f * float(i) - 0.5f;
  g.add_weight("conv.w", w);
  g.add_weight("conv.b", Tensor({2}));
  g.add_node(ir::OpType::Conv, "conv", {"rgb", "conv.w", "conv.b"},
             {{"group", int64_t(1)}, {"strides", std::vector<int64_t>{1, 1}}});
  g.add_node(ir::OpType::Resize, "up", {"conv"},
             {{"mode", std::string("nearest")}, {"scales", std::vector<float>{1.f, 1.f, 1.f, 1.f}}});
  g.add_node(ir::OpType::Add, "add", {"up", "geo"}, {}, {"sum"});
  g.add_node(ir::OpType::HardSigmoid, "aux", {"sum"}, {{"alpha", 0.25f}});
  g.nodes.back().training_only = true;
  g.add_output("sum");
  g.training_outputs.push_back("aux");
  return g;
}

const char* kGraph = "lv96x320.vgraph";
const char* kEveryField = "every_field.vgraph";

size_t first_difference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  size_t i = 0;
  while (i < std::min(a.size(), b.size()) && a[i] == b[i]) ++i;
  return i;
}

// The .vgraph writer gives the host's bytes on this target: the LiteViLNet graph the host exported,
// loaded and written again, and the every-field graph written here and by the host. (The host build
// writes the every-field file; under qemu-aarch64 this compares the aarch64 writer with x86-64's.)
TEST(DeployGraph, SerializesTheHostsBytes) {
  const auto lv = read_bytes(kDir / kGraph);
  ASSERT_GT(lv.size(), 1024u) << kDir / kGraph;
  const auto lv_again = ir::serialize(ir::deserialize(lv, kGraph));
  EXPECT_EQ(lv_again.size(), lv.size()) << kGraph;
  EXPECT_EQ(first_difference(lv_again, lv), lv.size()) << kGraph << ": first differing byte";
  const auto ef = ir::serialize(every_field_graph());
#if defined(VILRT_DEPLOY_WRITE_OUTPUTS)
  write_bytes(kDir / kEveryField, ef.data(), ef.size());
#endif
  const auto host = read_bytes(kDir / kEveryField);
  ASSERT_FALSE(host.empty()) << kDir / kEveryField << " (written by the host build's DeployGraph)";
  EXPECT_EQ(ef.size(), host.size()) << kEveryField;
  EXPECT_EQ(first_difference(ef, host), host.size()) << kEveryField << ": first differing byte";
  // And it loads back with every field.
  const ir::Graph back = ir::deserialize(host, kEveryField);
  EXPECT_EQ(back.metadata.size(), 2u);
  EXPECT_EQ(back.training_outputs, std::vector<std::string>{"aux"});
  ASSERT_EQ(back.nodes.size(), 4u);
  EXPECT_EQ(back.nodes[1].attr_string("mode"), "nearest");
  EXPECT_EQ(back.nodes[1].attr_floats("scales").size(), 4u);
  EXPECT_EQ(back.nodes[3].attr_float("alpha", 0.f), 0.25f);
  EXPECT_TRUE(back.nodes[3].training_only);
}

// The decision per pixel: logit > 0 (one channel) or the argmax class.
std::vector<int> decisions(const std::vector<float>& l, int64_t c) {
  const int64_t hw = int64_t(l.size()) / c;
  std::vector<int> d(static_cast<size_t>(hw));
  for (int64_t i = 0; i < hw; ++i) {
    if (c == 1) d[size_t(i)] = l[size_t(i)] > 0.f;
    else {
      int best = 0;
      for (int64_t k = 1; k < c; ++k)
        if (l[size_t(k * hw + i)] > l[size_t(best * hw + i)]) best = int(k);
      d[size_t(i)] = best;
    }
  }
  return d;
}

#if defined(VILRT_DEPLOY_WRITE_OUTPUTS)
// The host build records its CPU backend's outputs (best level) beside the plans.
TEST(DeployHost, WriteHostOutputs) {
  for (const char* name : kPlans) {
    const auto out = run_cpu(kDir / name, rt::CpuIsa::Auto);
    ASSERT_FALSE(out.empty()) << name;
    write_bytes(kDir / (std::string(name) + ".host.f32"), out.data(), out.size() * sizeof(float));
  }
}
#else
// One plan at every CPU level this build has and this CPU supports (under qemu-aarch64 7.2: scalar,
// neon, neon-fp16), each level run once and compared with the host's recorded outputs (FP32:
// max |dlogit| <= 1e-5 max |logit|; FP16: the same decision on >= 99.99 % of pixels). Every kernel
// must run a CPU fast path (none on the reference fallback) at the vector levels. The kernels
// against the reference kernels, level by level, are the CPU kernel harness's (deploy.cpu_kernels_*);
// the whole-network reference executor is left out here: under qemu it costs more than all levels.
void check_plan_on_every_level(const char* name) {
  const auto lv = levels();
#if defined(__aarch64__)
  ASSERT_NE(std::find(lv.begin(), lv.end(), rt::CpuIsa::Neon), lv.end()) << "aarch64 without ASIMD";
#endif
  const fs::path host = kDir / (std::string(name) + ".host.f32");
  const auto raw = read_bytes(host);
  ASSERT_FALSE(raw.empty()) << host << " (written by the host build's DeployHost.WriteHostOutputs)";
  std::vector<float> want(raw.size() / sizeof(float));
  std::memcpy(want.data(), raw.data(), want.size() * sizeof(float));
  const plan::Plan p = plan::load_plan(kDir / name);
  const auto& s = p.outputs.at(0).shape;
  const int64_t c = s.size() == 4 ? s[1] : 1;
  const bool fp16 = p.fp16;
  for (rt::CpuIsa isa : lv) {
    std::string d;
    const auto got = run_cpu(kDir / name, isa, &d);
    ASSERT_EQ(got.size(), want.size()) << name << " at " << rt::to_string(isa);
    if (isa != rt::CpuIsa::Scalar)
      EXPECT_NE(d.find("(0 on the reference fallback"), std::string::npos) << name << " at " << rt::to_string(isa) << "\n" << d;
    if (!fp16) {
      EXPECT_LE(rel_diff(got, want), 1e-5) << name << " at " << rt::to_string(isa) << " vs the host";
    } else {
      const auto a = decisions(got, c), b = decisions(want, c);
      size_t same = 0;
      for (size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
      EXPECT_GE(double(same) / double(a.size()), 0.9999) << name << " at " << rt::to_string(isa) << ": " << same << " of " << a.size();
    }
  }
}

TEST(DeployCpu, Fp32Plan) { check_plan_on_every_level(kPlans[0]); }
TEST(DeployCpu, Fp16Plan) { check_plan_on_every_level(kPlans[1]); }
#endif

}  // namespace
}  // namespace vilrt
