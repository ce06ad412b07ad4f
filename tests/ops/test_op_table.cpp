// The op table (ir/include/vilrt/ir/ops.def): stored codes, attribute defaults, completeness.
//
// Stored codes: plan files store activation and kernel-kind numbers. The table is their only source:
// each row carries its code, and the enums are expanded from that column. These tests expand the
// rows again, in row order, and require code == row position (dense, in order) — a row inserted
// anywhere but the end, or a row removed, renumbers every row after it and fails here; appending a
// row gives it the next code and passes.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "vilrt/plan/kernel_kind.h"
#include "vilrt/plan/plan.h"
#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"
#include "vilrt/onnx/importer.h"
#include "vilrt/reference/kernels.h"

namespace vilrt {
namespace {

using ir::Activation;
using ir::OpType;

struct CodeRow {
  std::string id;
  unsigned code;
  unsigned enum_value;
};

std::vector<CodeRow> activation_rows() {
  return {
#define VILRT_ACTIVATION(Id, name, code, ...) {#Id, code, unsigned(ir::Activation::Id)},
#include "vilrt/ir/ops.def"
  };
}

std::vector<CodeRow> kernel_kind_rows() {
  return {
#define VILRT_KERNEL_KIND(Id, code, ...) {#Id, code, unsigned(plan::KernelKind::Id)},
#include "vilrt/ir/ops.def"
  };
}

std::vector<CodeRow> eltwise_rows() {
  return {
#define VILRT_ELTWISE(Id, name, code, ...) {#Id, code, unsigned(ir::EwCode::Id)},
#include "vilrt/ir/ops.def"
  };
}

void expect_dense_in_row_order(const std::vector<CodeRow>& rows, const char* what) {
  ASSERT_FALSE(rows.empty());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].code, i) << what << " row " << i << " '" << rows[i].id
                               << "': stored codes are row positions; append new rows, never insert or renumber";
    EXPECT_EQ(rows[i].enum_value, rows[i].code) << what << " '" << rows[i].id << "': enum value differs from the table's code";
  }
}

TEST(OpTableCodes, ActivationsAreDenseInRowOrder) {
  const auto rows = activation_rows();
  expect_dense_in_row_order(rows, "activation");
  EXPECT_EQ(rows.size(), ir::all_activations().size());
  EXPECT_LE(rows.size(), size_t(ir::kEwFirstUnary)) << "activations must stay below the other element-wise codes";
  EXPECT_EQ(rows.front().id, "None") << "code 0 is 'no activation' (the plan file default)";
}

TEST(OpTableCodes, KernelKindsAreDenseInRowOrder) {
  const auto rows = kernel_kind_rows();
  expect_dense_in_row_order(rows, "kernel kind");
  ASSERT_EQ(rows.size(), size_t(plan::KernelKind::kCount));
  for (const auto& r : rows) {
    EXPECT_EQ(plan::kernel_kind_name(plan::KernelKind(r.code)), r.id);
    EXPECT_EQ(plan::kernel_kind_from_name(r.id), plan::KernelKind(r.code));
  }
}

TEST(OpTableCodes, EltwiseCodesAreUniqueAndInTheirRanges) {
  std::set<unsigned> seen;
  for (const auto& a : ir::all_activations()) seen.insert(unsigned(a.act));
  for (const auto& r : eltwise_rows()) {
    EXPECT_EQ(r.enum_value, r.code) << r.id;
    EXPECT_GE(r.code, unsigned(ir::kEwFirstUnary)) << r.id << " is in the activation range";
    EXPECT_TRUE(seen.insert(r.code).second) << r.id << " reuses code " << r.code;
  }
  EXPECT_EQ(seen.size(), ir::all_eltwise().size());
  // every unary / binary element-wise op has a code of its class
  for (const auto& s : ir::all_ops()) {
    if (!(s.flags & (ir::kUnary | ir::kBinary))) continue;
    ir::Attrs a;
    for (const auto& spec : s.attrs)
      if (spec.def) a[spec.name] = *spec.def;
    const auto c = ir::eltwise_code(s.type, a);
    ASSERT_TRUE(c.has_value()) << s.name << " has no element-wise code";
    const bool binary = int(*c) >= ir::kEwFirstBinary && int(*c) < ir::kEwFirstTernary;
    EXPECT_EQ(binary, (s.flags & ir::kBinary) != 0) << s.name;
  }
}

TEST(OpTableCodes, PlanRoundTripKeepsActivationCodes) {
  // A plan written and read again stores each activation by its table code.
  for (const auto& a : ir::all_activations()) {
    EXPECT_EQ(plan::activation_from_name(a.name), a.act);
    EXPECT_STREQ(plan::to_string(a.act), a.name);
    EXPECT_EQ(ir::activation_from_name(a.name), a.act);
  }
  EXPECT_FALSE(ir::is_valid_activation(unsigned(ir::all_activations().size())));
  EXPECT_THROW(plan::activation_from_name("swishy"), Error);
}

TEST(OpTableDefaults, DefaultsHaveTheirAttributeKind) {
  for (const auto& s : ir::all_ops())
    for (const auto& a : s.attrs) {
      if (a.required) EXPECT_FALSE(a.def.has_value()) << s.name << "." << a.name << " is required and has a default";
      if (a.def) EXPECT_EQ(ir::kind_of(*a.def), a.kind) << s.name << "." << a.name;
    }
}

TEST(OpTableDefaults, AccessorsReadTheTable) {
  ir::Node n;
  n.op = OpType::HardSigmoid;
  EXPECT_EQ(ir::attr_float(n, "alpha"), std::get<float>(ir::attr_default(OpType::HardSigmoid, "alpha")));
  n.attrs["alpha"] = 0.25f;
  EXPECT_EQ(ir::attr_float(n, "alpha"), 0.25f);
  EXPECT_THROW(ir::attr_float(n, "gamma"), Error);                   // not an attribute of the op
  EXPECT_THROW(ir::attr_default(OpType::Concat, "axis"), Error);     // required: no default
  EXPECT_EQ(ir::eca_pad({}, 5), 2);
  EXPECT_EQ(ir::eca_pad({{"pad", int64_t(1)}}, 5), 1);
  // the activations of fused ops default to the table's values
  EXPECT_EQ(ir::activation_attr(OpType::FusedConv, {}, "activation"), Activation::None);
  EXPECT_EQ(ir::activation_attr(OpType::CoordAttention, {}, "activation"), Activation::HardSwish);
  EXPECT_EQ(ir::activation_attr(OpType::SqueezeExcite, {}, "gate"), Activation::HardSigmoid);
  EXPECT_THROW(ir::activation_attr(OpType::FusedConv, {{"activation", std::string("swishy")}}, "activation"), Error);
  // the plan epilogue's defaults are FusedConv's
  const plan::Epilogue e;
  EXPECT_EQ(e.alpha, ir::attr_float(OpType::FusedConv, {}, "alpha"));
  EXPECT_EQ(e.beta, ir::attr_float(OpType::FusedConv, {}, "beta"));
}

TEST(OpTableActivations, ActivationOfSelectsByAttribute) {
  EXPECT_EQ(ir::activation_of(OpType::Gelu, {}), Activation::Gelu);
  EXPECT_EQ(ir::activation_of(OpType::Gelu, {{"approximate", std::string("tanh")}}), Activation::GeluTanh);
  EXPECT_EQ(ir::activation_of(OpType::Gelu, {{"approximate", std::string("fast")}}), std::nullopt);
  EXPECT_EQ(ir::activation_of(OpType::Add, {}), std::nullopt);
  EXPECT_EQ(ir::activation_of(OpType::Identity, {}), std::nullopt);
  for (const auto& a : ir::all_activations()) {
    if (a.act == Activation::None) continue;
    ir::Attrs at;
    if (a.select_attr) at[a.select_attr] = std::string(a.select_value);
    EXPECT_EQ(ir::activation_of(a.op, at), a.act) << a.name;
    EXPECT_TRUE(ir::is_unary_elementwise(a.op)) << a.name << ": its op is not unary element-wise";
  }
}

TEST(OpTableCompleteness, EveryOpHasAReferenceKernel) {
  for (const auto& s : ir::all_ops()) EXPECT_TRUE(ref::has_kernel(s.type)) << s.name;
}

TEST(OpTableCompleteness, EveryOpHasAnOnnxMappingOrIsMarkedInternal) {
  const auto onnx_ops = onnx::supported_ops();
  for (const auto& s : ir::all_ops()) {
    if (s.flags & (ir::kInternal | ir::kPattern)) {
      EXPECT_EQ(s.onnx, nullptr) << s.name << " is marked internal / pattern-made and names an ONNX op";
      continue;
    }
    ASSERT_NE(s.onnx, nullptr) << s.name << ": no ONNX mapping and not marked internal";
    EXPECT_NE(std::find(onnx_ops.begin(), onnx_ops.end(), s.onnx), onnx_ops.end())
        << s.name << ": ONNX op " << s.onnx << " is not in the ONNX frontend's table";
  }
}

TEST(OpTableCompleteness, EveryOpWithAKernelKindLowers) {
  // every op but the view-like and conv ones has a plan kernel kind whose reference op it is
  for (const auto& s : ir::all_ops()) {
    if (s.type == OpType::Reshape || s.type == OpType::Flatten || s.type == OpType::Identity || s.type == OpType::Dropout ||
        s.type == OpType::Conv)
      continue;
    bool found = false;
    for (size_t k = 0; k < size_t(plan::KernelKind::kCount); ++k) {
      const auto& info = plan::kernel_kind_info(plan::KernelKind(k));
      found = found || (info.op && *info.op == s.type);
    }
    EXPECT_TRUE(found) << s.name << " has no plan kernel kind";
  }
}

TEST(OpTableCompleteness, EveryActivationHasAReferenceImplementation) {
  for (const auto& a : ir::all_activations()) {
    float v = 0.f;
    EXPECT_NO_THROW(v = ref::activate(a.act, -0.75f, 0.2f, 0.5f)) << a.name;
    if (a.act != Activation::None) EXPECT_NE(v, -0.75f) << a.name << " acts as the identity at -0.75";
  }
}

}  // namespace
}  // namespace vilrt
