// vilrt_glsl_codes OUT.glsl — writes the GLSL header of the op table's activation and element-wise
// codes (ACT_* = plan::Activation values, EW_* = ir::EwCode values), expanded from ops.def. Run by
// CMake at build time (ir/CMakeLists.txt); shaders include the result through common.glsl.
// Failure: exit status 1 with a message on stderr when OUT cannot be written.
#include <cctype>
#include <cstdio>
#include <string>

#include "vilrt/ir/ops.h"

namespace {

std::string upper(const char* s) {
  std::string r;
  for (; *s; ++s) r += char(std::toupper(static_cast<unsigned char>(*s)));
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: vilrt_glsl_codes OUT.glsl\n");
    return 1;
  }
  std::string out =
      "// Generated from ir/include/vilrt/ir/ops.def by ir/tools/glsl_codes.cpp: do not edit.\n"
      "// ACT_*: activations (plan::Activation values); EW_*: other element-wise codes (ir::EwCode).\n";
  auto def = [&](const std::string& name, int code) { out += "#define " + name + " " + std::to_string(code) + "\n"; };
#define VILRT_ACTIVATION(Id, name, code, ...) def("ACT_" + upper(name), code);
#define VILRT_ELTWISE(Id, name, code, ...) def("EW_" + upper(name), code);
#include "vilrt/ir/ops.def"
  def("EW_FIRST_UNARY", vilrt::ir::kEwFirstUnary);
  def("EW_FIRST_BINARY", vilrt::ir::kEwFirstBinary);
  def("EW_FIRST_TERNARY", vilrt::ir::kEwFirstTernary);
  std::FILE* f = std::fopen(argv[1], "wb");
  if (!f || std::fwrite(out.data(), 1, out.size(), f) != out.size() || std::fclose(f) != 0) {
    std::fprintf(stderr, "vilrt_glsl_codes: cannot write %s\n", argv[1]);
    return 1;
  }
  return 0;
}
