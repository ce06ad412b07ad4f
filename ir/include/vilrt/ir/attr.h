// vilrt/ir/attr.h — typed node attributes.
// Value types; no shared state.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace vilrt::ir {

enum class AttrKind { Int, Float, Ints, Floats, String };
const char* to_string(AttrKind k);

using AttrValue = std::variant<int64_t, float, std::vector<int64_t>, std::vector<float>, std::string>;
AttrKind kind_of(const AttrValue& v);

// Ordered map: serialization and printing are deterministic.
using Attrs = std::map<std::string, AttrValue>;

[[noreturn]] void attr_kind_error(const std::string& owner, const std::string& k, AttrKind actual, AttrKind expected);

// The strict lookup behind every typed accessor (these below, the op table's defaults in ops.h, the
// Node accessors): attribute k of kind T, or def when absent; another kind throws (below).
template <typename T>
T typed_attr(const Attrs& a, const std::string& k, const std::string& owner, T def = T{}) {
  auto it = a.find(k);
  if (it == a.end()) return def;
  if (const T* v = std::get_if<T>(&it->second)) return *v;
  attr_kind_error(owner, k, kind_of(it->second), kind_of(AttrValue(def)));
}

// Typed lookups in an attribute map (a plan kernel's, for instance): the value of attribute k, or
// def when absent. A value of another kind throws Error(InvalidModel) "<owner>: attribute 'k' has
// kind <actual>, expected <expected>", where owner names the node or kernel (index, name, op).
int64_t attr_int(const Attrs& a, const std::string& k, int64_t def, const std::string& owner);
float attr_float(const Attrs& a, const std::string& k, float def, const std::string& owner);
std::vector<int64_t> attr_ints(const Attrs& a, const std::string& k, std::vector<int64_t> def, const std::string& owner);
std::vector<float> attr_floats(const Attrs& a, const std::string& k, std::vector<float> def, const std::string& owner);
std::string attr_string(const Attrs& a, const std::string& k, std::string def, const std::string& owner);

}  // namespace vilrt::ir
