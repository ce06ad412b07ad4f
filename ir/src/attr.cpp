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

namespace {
template <typename T>
T typed(const Attrs& a, const std::string& k, T def, const std::string& owner) {
  auto it = a.find(k);
  if (it == a.end()) return def;
  if (const T* v = std::get_if<T>(&it->second)) return *v;
  fail(ErrorCategory::InvalidModel, "{}: attribute '{}' has kind {}, expected {}", owner, k, to_string(kind_of(it->second)),
       to_string(kind_of(AttrValue(def))));
}
}  // namespace

int64_t attr_int(const Attrs& a, const std::string& k, int64_t def, const std::string& owner) { return typed(a, k, def, owner); }
float attr_float(const Attrs& a, const std::string& k, float def, const std::string& owner) { return typed(a, k, def, owner); }
std::vector<int64_t> attr_ints(const Attrs& a, const std::string& k, std::vector<int64_t> def, const std::string& owner) {
  return typed(a, k, std::move(def), owner);
}
std::vector<float> attr_floats(const Attrs& a, const std::string& k, std::vector<float> def, const std::string& owner) {
  return typed(a, k, std::move(def), owner);
}
std::string attr_string(const Attrs& a, const std::string& k, std::string def, const std::string& owner) {
  return typed(a, k, std::move(def), owner);
}

}  // namespace vilrt::ir
