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

}  // namespace vilrt::ir
