// Attribute defaults, the activation set and the element-wise codes, read from ops.def.
#include <fmt/format.h>

#include "vilrt/error.h"
#include "vilrt/ir/graph.h"
#include "vilrt/ir/ops.h"

namespace vilrt::ir {

const AttrSpec& attr_spec(OpType op, std::string_view name) {
  for (const auto& a : op_schema(op).attrs)
    if (name == a.name) return a;
  fail(ErrorCategory::Internal, "op {} has no attribute '{}' in the op table", op_name(op), name);
}

const AttrValue& attr_default(OpType op, std::string_view name) {
  const AttrSpec& s = attr_spec(op, name);
  if (!s.def) fail(ErrorCategory::Internal, "attribute '{}' of op {} has no default in the op table", name, op_name(op));
  return *s.def;
}

namespace {

// The attribute as T: present, of kind T (else InvalidModel naming the op, the attribute and both
// kinds: the strict lookup of vilrt/ir/attr.h), or the op table's default.
template <typename T>
T typed_or_default(OpType op, const Attrs& a, std::string_view name) {
  const std::string key(name);
  if (a.count(key)) return typed_attr<T>(a, key, op_name(op));
  const AttrValue& d = attr_default(op, name);
  if (const T* v = std::get_if<T>(&d)) return *v;
  fail(ErrorCategory::Internal, "op {}: the op table's default of '{}' is {}", op_name(op), name, to_string(kind_of(d)));
}

}  // namespace

int64_t attr_int(OpType op, const Attrs& a, std::string_view name) { return typed_or_default<int64_t>(op, a, name); }
float attr_float(OpType op, const Attrs& a, std::string_view name) { return typed_or_default<float>(op, a, name); }
std::string attr_string(OpType op, const Attrs& a, std::string_view name) { return typed_or_default<std::string>(op, a, name); }

int64_t attr_int(const Node& n, std::string_view name) { return attr_int(n.op, n.attrs, name); }
float attr_float(const Node& n, std::string_view name) { return attr_float(n.op, n.attrs, name); }
std::string attr_string(const Node& n, std::string_view name) { return attr_string(n.op, n.attrs, name); }

int64_t eca_pad(const Attrs& a, int64_t k) {
  auto it = a.find("pad");
  if (it == a.end()) return (k - 1) / 2;
  return attr_int(OpType::Eca, a, "pad");
}

// ---- activations ----

const std::vector<ActivationInfo>& all_activations() {
  static const std::vector<ActivationInfo> t = [] {
    std::vector<ActivationInfo> v = {
#define VILRT_ACTIVATION(Id, name, code, since, op, sel_attr, sel_value, cpu, vulkan) \
  {Activation::Id, #Id, name, OpType::op, sel_attr, sel_value, cpu, vulkan},
#include "vilrt/ir/ops.def"
    };
    for (size_t i = 0; i < v.size(); ++i)
      if (size_t(v[i].act) != i) fail(ErrorCategory::Internal, "activation table: row {} ('{}') has code {}", i, v[i].name, unsigned(v[i].act));
    if (v.size() > size_t(kEwFirstUnary)) fail(ErrorCategory::Internal, "activation table has {} rows, at most {} fit", v.size(), kEwFirstUnary);
    return v;
  }();
  return t;
}

bool is_valid_activation(unsigned value) { return value < all_activations().size(); }

const ActivationInfo& activation_info(Activation a) {
  if (!is_valid_activation(unsigned(a))) fail(ErrorCategory::Internal, "activation #{} is not in the op table", unsigned(a));
  return all_activations()[size_t(a)];
}

const char* activation_name(Activation a) { return activation_info(a).name; }

std::optional<Activation> activation_from_name(std::string_view name) {
  for (const auto& r : all_activations())
    if (name == r.name) return r.act;
  return std::nullopt;
}

Activation activation_attr(OpType op, const Attrs& a, std::string_view field) {
  const std::string name = attr_string(op, a, field);
  if (auto act = activation_from_name(name)) return *act;
  std::string known;
  for (const auto& r : all_activations()) known += fmt::format("{}{}", known.empty() ? "" : ", ", r.name);
  fail(ErrorCategory::InvalidModel, "attribute '{}' = '{}' ({})", field, name, known);
}

std::optional<Activation> activation_of(OpType op, const Attrs& a) {
  if (op == OpType::Identity) return std::nullopt;
  for (const auto& r : all_activations()) {
    if (r.op != op) continue;
    if (!r.select_attr || attr_string(op, a, r.select_attr) == r.select_value) return r.act;
  }
  return std::nullopt;
}

std::optional<Activation> activation_of(const Node& n) { return activation_of(n.op, n.attrs); }

// ---- element-wise codes ----

const std::vector<EltwiseInfo>& all_eltwise() {
  static const std::vector<EltwiseInfo> t = [] {
    std::vector<EltwiseInfo> v;
    for (const auto& r : all_activations())
      v.push_back({EwCode(r.act), r.name, r.act == Activation::None ? std::nullopt : std::optional<OpType>(r.op)});
    const EltwiseInfo rows[] = {
#define VILRT_ELTWISE(Id, name, code, op) \
  {EwCode::Id, name, OpType::op == OpType::kCount ? std::nullopt : std::optional<OpType>(OpType::op)},
#include "vilrt/ir/ops.def"
    };
    for (const auto& r : rows) {
      if (int(r.code) < kEwFirstUnary) fail(ErrorCategory::Internal, "element-wise code '{}' = {} is in the activation range", r.name, int(r.code));
      v.push_back(r);
    }
    return v;
  }();
  return t;
}

std::optional<EwCode> eltwise_code(OpType op, const Attrs& a) {
  if (auto act = activation_of(op, a)) return EwCode(*act);
  for (const auto& r : all_eltwise())
    if (!is_activation_code(r.code) && r.op == op) return r.code;
  return std::nullopt;
}

bool is_eltwise_op(OpType op) {
  for (const auto& r : all_eltwise())
    if (r.op == op) return true;
  return false;
}

}  // namespace vilrt::ir
