#include "case_table.h"

#include <set>
#include <stdexcept>

#include <fmt/format.h>

namespace vilrt::conformance {

const char* target_name(Target t) {
  switch (t) {
    case Target::Reference: return "reference";
    case Target::Cpu: return "cpu";
    case Target::Vulkan: return "vulkan";
  }
  return "?";
}

std::string Config::str() const {
  std::string s = fmt::format("{} {}", target_name(target), regime_name(regime));
  if (target == Target::Cpu) s += std::string(" ") + rt::to_string(isa);
  s += layout == compiler::LayoutPolicy::Packed ? " nc4hw4" : " plain";
  if (target == Target::Vulkan) s += texels ? " texels on" : " texels off";
  return s;
}

std::string Builder::in(Shape s, float lo, float hi) {
  const std::string name = "x" + std::to_string(b.feeds.size());
  b.g.add_input(name, s);
  Tensor t(std::move(s));
  fill_uniform(t, seed++, lo, hi);
  b.feeds[name] = std::move(t);
  return name;
}

std::string Builder::w(Shape s, float lo, float hi) {
  const std::string name = "w" + std::to_string(b.g.weights.size());
  Tensor t(std::move(s));
  fill_uniform(t, seed++ + 100, lo, hi);
  b.g.add_weight(name, std::move(t));
  return name;
}

Built Builder::done(ir::OpType op, std::vector<std::string> ins, ir::Attrs a) {
  b.g.name = "conformance";
  b.g.add_output(b.g.add_node(op, "k", std::move(ins), std::move(a)));
  ir::verify(b.g);
  return std::move(b);
}

const std::vector<Case>& cases() {
  static const std::vector<Case> all = [] {
    std::vector<Case> v;
    add_conv_cases(v);
    add_op_cases(v);
    add_large_cases(v);
    std::set<std::string> names;
    for (auto& c : v) {
      for (char& ch : c.name)
        if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
      if (!names.insert(c.name).second) throw std::logic_error("two conformance cases named " + c.name);
    }
    return v;
  }();
  return all;
}

const Case& case_named(const std::string& name) {
  for (const auto& c : cases())
    if (c.name == name) return c;
  throw std::out_of_range("no conformance case named " + name);
}

}  // namespace vilrt::conformance
