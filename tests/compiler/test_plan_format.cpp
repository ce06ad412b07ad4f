// The plan file: round trip, determinism, and refusal of truncated, corrupted, newer and
// semantically broken plans with a message naming the failed check.
#include <cstring>
#include <filesystem>
#include <map>

#include "test_util.h"
#include "vilrt/plan/half.h"

namespace vilrt::testing {
namespace {

using namespace vilrt::compiler;

ir::Graph small_net() {
  G b;
  b.g.name = "small";
  b.g.add_input("x", {1, 3, 8, 8});
  b.g.metadata["input.x.mean"] = "0.5,0.5,0.5";
  b.g.metadata["input.x.std"] = "0.25,0.25,0.25";
  std::string y = b.op(OpType::Relu, "r", {b.bn("bn", b.conv("c1", "x", 3, 8, 3, 2, 1, false), 8)});
  std::string z = b.conv("c2", y, 8, 8, 3, 1, 8);
  b.g.add_output(b.op(OpType::Add, "res", {y, z}));
  ir::verify(b.g);
  return b.g;
}

std::string error_of(const std::vector<uint8_t>& bytes) {
  try {
    plan::deserialize(bytes, "test.plan");
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::InvalidModel);
    return e.what();
  }
  return "";
}

TEST(PlanFormat, RoundTripIsExact) {
  const auto r = compile(small_net());
  const auto bytes = plan::serialize(r.plan);
  ASSERT_GT(bytes.size(), plan::kHeaderBytes);
  EXPECT_EQ(std::memcmp(bytes.data(), "VILRTPLN", 8), 0);
  const plan::Plan back = plan::deserialize(bytes);
  EXPECT_EQ(plan::serialize(back), bytes);
  EXPECT_EQ(back.kernels.size(), r.plan.kernels.size());
  EXPECT_EQ(back.inputs.at(0).mean, (std::vector<float>{0.5f, 0.5f, 0.5f}));
  EXPECT_EQ(back.model_hash, model_hash(small_net()));
  EXPECT_LE(plan_vs_reference(small_net(), back), 1e-5);
  const auto path = std::filesystem::temp_directory_path() / "vilrt_test_roundtrip.plan";
  plan::save_plan(back, path);
  EXPECT_EQ(plan::serialize(plan::load_plan(path)), bytes);
  std::filesystem::remove(path);
  const std::string d = plan::describe_plan(back);
  EXPECT_NE(d.find("ConvDepthwise"), std::string::npos) << d;
  EXPECT_NE(d.find("arena"), std::string::npos);
}

TEST(PlanFormat, CompilingTwiceGivesIdenticalBytes) {
  CompileOptions o;
  o.fp16 = true;
  EXPECT_EQ(plan::serialize(compile(small_net(), o).plan), plan::serialize(compile(small_net(), o).plan));
  EXPECT_NE(plan::serialize(compile(small_net()).plan), plan::serialize(compile(small_net(), o).plan));
}

// Precision bf16 is a plan field: recorded (with fp16 storage), round-tripped, printed by describe
// (vilrt inspect), the conv writing the graph output kept FP32; fp32 / fp16 plans carry no bf16 and
// serialize as before (the field is absent, so plans from before it read bf16 = false).
TEST(PlanFormat, PrecisionBf16IsRecorded) {
  CompileOptions o;
  o.bf16 = true;
  const plan::Plan p = compile(small_net(), o).plan;
  EXPECT_TRUE(p.bf16);
  EXPECT_TRUE(p.fp16);
  EXPECT_STREQ(plan::precision_name(p), "bf16");
  const plan::Plan back = plan::deserialize(plan::serialize(p));
  EXPECT_TRUE(back.bf16);
  EXPECT_NE(plan::describe_plan(back).find("precision bf16"), std::string::npos) << plan::describe_plan(back);
  CompileOptions h;
  h.fp16 = true;
  const plan::Plan p16 = compile(small_net(), h).plan;
  EXPECT_FALSE(p16.bf16);
  EXPECT_STREQ(plan::precision_name(p16), "fp16");
  EXPECT_STREQ(plan::precision_name(compile(small_net()).plan), "fp32");
  EXPECT_NE(plan::serialize(p), plan::serialize(p16));
  // An fp16 plan's bytes do not change with the field (flatbuffers leaves a false bool out).
  plan::Plan again = plan::deserialize(plan::serialize(p16));
  EXPECT_EQ(plan::serialize(again), plan::serialize(p16));
  // bf16 without fp16 storage is refused, naming the field.
  plan::Plan bad = compile(small_net()).plan;
  bad.bf16 = true;
  const std::string e = error_of(plan::serialize(bad));
  EXPECT_NE(e.find("field bf16"), std::string::npos) << e;
}

TEST(PlanFormat, Bf16KeepsTheLogitsConvFp32) {
  G b;
  b.g.name = "head";
  b.g.add_input("x", {1, 8, 6, 6});
  const std::string y = b.conv("c1", "x", 8, 8, 3, 1, 1);
  b.g.add_output(b.conv("logits", y, 8, 1, 1, 1, 1, false));
  ir::verify(b.g);
  CompileOptions o;
  o.bf16 = true;
  const plan::Plan p = compile(b.g, o).plan;
  int islands = 0;
  for (const auto& k : p.kernels)
    if (k.fp32_reason == "logits conv") {
      ++islands;
      EXPECT_EQ(k.storage, plan::DType::F32) << k.name;
    }
  EXPECT_EQ(islands, 1);
}

// Which convs of a bf16 plan may take BF16 dot products is a per-kernel field: by default the dense
// convs from 32 output channels per group; with bf16_all_convs every dense conv (the calibration's
// candidates). Never a depthwise conv, an FP32 island (the logits conv) or a plan of another precision.
TEST(PlanFormat, Bf16ConvFlagsFollowTheRuleAndAreVerified) {
  G b;
  b.g.name = "flags";
  b.g.add_input("x", {1, 16, 8, 8});
  const std::string wide = b.conv("wide", "x", 16, 48, 3, 1, 1);      // 48 output channels
  const std::string narrow = b.conv("narrow", wide, 48, 16, 1, 1, 1);  // 16
  const std::string dw = b.conv("dw", narrow, 16, 16, 3, 1, 16);      // depthwise
  b.g.add_output(b.conv("logits", dw, 16, 1, 1, 1, 1, false));
  ir::verify(b.g);
  auto flags = [](const plan::Plan& p) {
    std::map<std::string, bool> f;
    for (const auto& k : p.kernels) f[k.name] = k.bf16;
    return f;
  };
  CompileOptions o;
  o.bf16 = true;
  const plan::Plan def = compile(b.g, o).plan;
  EXPECT_EQ(flags(def), (std::map<std::string, bool>{{"wide", true}, {"narrow", false}, {"dw", false}, {"logits", false}}));
  o.bf16_all_convs = true;
  const plan::Plan all = compile(b.g, o).plan;
  EXPECT_EQ(flags(all), (std::map<std::string, bool>{{"wide", true}, {"narrow", true}, {"dw", false}, {"logits", false}}));
  const plan::Plan back = plan::deserialize(plan::serialize(all));
  EXPECT_EQ(flags(back), flags(all));
  EXPECT_NE(plan::describe_plan(back).find("bf16 dot products allowed on 2 of 3 dense convs"), std::string::npos)
      << plan::describe_plan(back);
  CompileOptions h;
  h.fp16 = true;
  h.bf16_all_convs = true;  // ignored without bf16
  for (const auto& [name, on] : flags(compile(b.g, h).plan)) EXPECT_FALSE(on) << name;

  auto refused = [&](plan::Plan p, const std::string& want) {
    const std::string e = error_of(plan::serialize(p));
    EXPECT_NE(e.find(want), std::string::npos) << e;
  };
  auto index_of = [](const plan::Plan& p, const std::string& name) {
    for (size_t i = 0; i < p.kernels.size(); ++i)
      if (p.kernels[i].name == name) return i;
    return p.kernels.size();
  };
  plan::Plan fp16 = compile(b.g, h).plan;
  fp16.kernels[index_of(fp16, "wide")].bf16 = true;
  refused(fp16, "field bf16 is set in a plan whose precision is fp16");
  plan::Plan island = all;
  island.kernels[index_of(island, "logits")].bf16 = true;
  refused(island, "field bf16 is set on an FP32 island (logits conv)");
  G c;
  c.g.name = "act";
  c.g.add_input("x", {1, 4, 4, 4});
  c.g.add_output(c.op(OpType::Relu, "r", {"x"}));
  ir::verify(c.g);
  plan::Plan act = compile(c.g, o).plan;
  act.kernels.at(0).bf16 = true;
  refused(act, "field bf16 is set on a kernel that is not a conv");
}

TEST(PlanFormat, TruncatedPlansAreRefused) {
  const auto bytes = plan::serialize(compile(small_net()).plan);
  for (size_t keep : {size_t(0), size_t(7), size_t(31), size_t(32), bytes.size() / 2, bytes.size() - 1}) {
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(keep));
    const std::string e = error_of(cut);
    EXPECT_NE(e.find("truncated"), std::string::npos) << keep << ": " << e;
    EXPECT_NE(e.find("size check"), std::string::npos) << e;
  }
}

TEST(PlanFormat, FlippedBytesFailTheChecksum) {
  const auto bytes = plan::serialize(compile(small_net()).plan);
  for (size_t at : {size_t(20), size_t(40), bytes.size() / 3, bytes.size() - 5}) {
    auto bad = bytes;
    bad[at] ^= 0x10;
    const std::string e = error_of(bad);
    EXPECT_TRUE(e.find("checksum check") != std::string::npos || e.find("size check") != std::string::npos) << at << ": " << e;
  }
  auto bad = bytes;
  bad[bytes.size() / 2] ^= 0xFF;
  EXPECT_NE(error_of(bad).find("checksum mismatch"), std::string::npos);
  auto magic = bytes;
  magic[0] = 'X';
  EXPECT_NE(error_of(magic).find("magic"), std::string::npos);
}

TEST(PlanFormat, NewerFormatVersionIsRefused) {
  auto bytes = plan::serialize(compile(small_net()).plan);
  const uint32_t v = plan::kFormatVersion + 1;
  std::memcpy(bytes.data() + 8, &v, 4);
  plan::reseal(bytes);
  const std::string e = error_of(bytes);
  EXPECT_NE(e.find("newer than this build supports"), std::string::npos) << e;
  // a payload claiming a newer version behind a current header is refused semantically too
  plan::Plan p = compile(small_net()).plan;
  p.format_version = plan::kFormatVersion + 1;
  EXPECT_THROW(plan::verify(p), Error);
}

TEST(PlanFormat, GarbagePayloadFailsTheVerifier) {
  auto bytes = plan::serialize(compile(small_net()).plan);
  const uint32_t root = 0x7FFFFFF0u;  // root table offset far outside the buffer
  std::memcpy(bytes.data() + plan::kHeaderBytes, &root, 4);
  plan::reseal(bytes);
  const std::string e = error_of(bytes);
  EXPECT_NE(e.find("verifier check"), std::string::npos) << e;
}

TEST(PlanFormat, SemanticChecksNameWhatIsWrong) {
  const plan::Plan good = compile(small_net()).plan;
  auto refused = [](const plan::Plan& p) { return error_of(plan::serialize(p)); };
  {
    plan::Plan p = good;
    p.bindings[1].offset = p.memory.arena_bytes;  // outside the arena
    const std::string e = refused(p);
    EXPECT_NE(e.find("semantic check failed"), std::string::npos) << e;
    EXPECT_NE(e.find("outside the arena"), std::string::npos) << e;
  }
  {
    plan::Plan p = good;
    p.weight_refs[0].shape.push_back(2);  // shape says twice the bytes
    EXPECT_NE(refused(p).find("needs"), std::string::npos);
  }
  {
    plan::Plan p = good;
    p.weight_refs[0].offset = p.weights.size();  // past the blob
    EXPECT_NE(refused(p).find("weight blob"), std::string::npos);
  }
  {
    plan::Plan p = good;
    p.kernels[0].operands[0].index = 9999;
    EXPECT_NE(refused(p).find("operand 0 names binding 9999"), std::string::npos);
  }
  {
    plan::Plan p = good;
    p.kernels[0].kind = plan::KernelKind(999);
    EXPECT_NE(refused(p).find("unknown kernel kind"), std::string::npos);
  }
  {
    plan::Plan p = good;
    p.memory.arena_bytes = 16;
    EXPECT_NE(refused(p).find("outside the arena"), std::string::npos);
  }
}

TEST(Half, ConversionRoundsToNearestEven) {
  using plan::float_to_half;
  using plan::half_to_float;
  EXPECT_EQ(float_to_half(1.f), 0x3C00);
  EXPECT_EQ(float_to_half(-2.f), 0xC000);
  EXPECT_EQ(float_to_half(65504.f), 0x7BFF);
  EXPECT_EQ(float_to_half(65520.f), 0x7C00);  // rounds up to infinity
  EXPECT_EQ(float_to_half(1e-9f), 0x0000);
  EXPECT_EQ(float_to_half(5.9604645e-8f), 0x0001);  // smallest subnormal
  EXPECT_EQ(float_to_half(1.f + 1.f / 2048.f), 0x3C00);  // tie -> even
  EXPECT_EQ(float_to_half(1.f + 3.f / 2048.f), 0x3C02);  // tie -> even (up)
  EXPECT_TRUE(std::isnan(half_to_float(float_to_half(NAN))));
  for (uint32_t h = 0; h < 0x7C00; ++h) EXPECT_EQ(float_to_half(half_to_float(uint16_t(h))), h);
}

}  // namespace
}  // namespace vilrt::testing
