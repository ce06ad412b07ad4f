#include "vilrt/ir/attr.h"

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

}  // namespace vilrt::ir
