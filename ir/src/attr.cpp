#include "vilrt/ir/attr.h"

#include "vilrt/error.h"

namespace vilrt::ir {

const char* to_string(AttrKind k) {
  switch (k) {
    case AttrKind::Int: return "int";
    case AttrKind::Float: return "float";
    case AttrKind::Ints: return "ints";
    case AttrKind::Floats: return "floats";
    case AttrKind::String: return "string";
  }
  return "?";
}

AttrKind kind_of(const AttrValue& v) { return static_cast<AttrKind>(v.index()); }

void attr_kind_error(const std::string& owner, const std::string& k, AttrKind actual, AttrKind expected) {
  fail(ErrorCategory::InvalidModel, "{}: attribute '{}' has kind {}, expected {}", owner, k, to_string(actual), to_string(expected));
}


int64_t attr_int(const Attrs& a, const std::string& k, int64_t def, const std::string& owner) { return typed_attr(a, k, owner, def); }
float attr_float(const Attrs& a, const std::string& k, float def, const std::string& owner) { return typed_attr(a, k, owner, def); }
std::vector<int64_t> attr_ints(const Attrs& a, const std::string& k, std::vector<int64_t> def, const std::string& owner) {
  return typed_attr(a, k, owner, std::move(def));
}
std::vector<float> attr_floats(const Attrs& a, const std::string& k, std::vector<float> def, const std::string& owner) {
  return typed_attr(a, k, owner, std::move(def));
}
std::string attr_string(const Attrs& a, const std::string& k, std::string def, const std::string& owner) {
  return typed_attr(a, k, owner, std::move(def));
}

}  // namespace vilrt::ir
