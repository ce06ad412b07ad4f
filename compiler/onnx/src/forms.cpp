// The ONNX-level exporter-form rewrites (forms.h).
#include "forms.h"

#include <cmath>
#include <optional>
#include <set>
#include <unordered_map>

#include "proto.h"
#include "vilrt/error.h"

namespace vilrt::onnx::detail {

namespace {

using ::onnx::NodeProto;

bool near(double v, double want) { return std::abs(v - want) <= 1e-6 * std::max(1.0, std::abs(want)); }

class Forms {
 public:
  Forms(const ::onnx::GraphProto& g, int opset, const std::filesystem::path& ext)
      : opset_(opset), ext_(ext), nodes_(g.node().begin(), g.node().end()), removed_(nodes_.size(), false) {
    for (const auto& t : g.initializer()) init_[t.name()] = &t;
    for (size_t i = 0; i < nodes_.size(); ++i)
      for (const auto& o : nodes_[i].output()) {
        prod_[o] = int(i);
        names_.insert(o);
      }
    for (const auto& n : nodes_)
      for (const auto& in : n.input()) ++readers_[in];
    for (const auto& o : g.output()) ++readers_[o.name()];
    for (const auto& t : g.initializer()) names_.insert(t.name());
    for (const auto& vi : g.input()) names_.insert(vi.name());
  }

  std::vector<NodeProto> run(std::map<std::string, int>& counts) {
    for (size_t i = 0; i < nodes_.size(); ++i)
      if (!removed_[i] && nodes_[i].op_type() == "Clip" && relu_clip(i)) ++counts["relu-clip"];
    for (size_t i = 0; i < nodes_.size(); ++i) {
      if (removed_[i] || !nodes_[i].domain().empty()) continue;
      const std::string& op = nodes_[i].op_type();
      if (op == "Where" && lerp_where(i)) ++counts["lerp-where"];
      else if (op == "Div" && softmax(i)) ++counts["softmax"];
      else if ((op == "Reciprocal" || op == "Div") && sigmoid(i)) ++counts["sigmoid"];
      else if (op == "Clip" && hardswish(i)) ++counts["hardswish"];
      else if ((op == "Mul" || op == "Div") && times_one(i)) ++counts["times-one"];
    }
    std::vector<NodeProto> out;
    for (size_t i = 0; i < nodes_.size(); ++i) {
      if (removed_[i]) continue;
      const auto b = before_.find(i);
      if (b != before_.end()) out.insert(out.end(), b->second.begin(), b->second.end());
      out.push_back(nodes_[i]);
    }
    return out;
  }

 private:
  int opset_;
  const std::filesystem::path& ext_;
  std::vector<NodeProto> nodes_;
  std::vector<bool> removed_;
  std::unordered_map<std::string, int> prod_, readers_;
  std::unordered_map<std::string, const ::onnx::TensorProto*> init_;
  std::map<size_t, std::vector<NodeProto>> before_;  // new nodes placed before node i
  std::set<std::string> names_;

  // The live node producing t with op `op`, else nullptr.
  const NodeProto* producer(const std::string& t, const char* op) const {
    const auto it = prod_.find(t);
    if (it == prod_.end() || removed_[size_t(it->second)]) return nullptr;
    const NodeProto& n = nodes_[size_t(it->second)];
    return n.op_type() == op && n.domain().empty() ? &n : nullptr;
  }
  int reads(const std::string& t) const {
    const auto it = readers_.find(t);
    return it == readers_.end() ? 0 : it->second;
  }

  // A constant's values (initializer or Constant node), else nullopt.
  std::optional<std::vector<double>> values(const std::string& t) const {
    try {
      if (const auto it = init_.find(t); it != init_.end()) return as_doubles(read_tensor(*it->second, ext_));
      const NodeProto* c = producer(t, "Constant");
      if (!c || c->attribute_size() != 1) return std::nullopt;
      const auto& a = c->attribute(0);
      if (a.name() == "value") return as_doubles(read_tensor(a.t(), ext_));
      if (a.name() == "value_float") return std::vector<double>{a.f()};
      if (a.name() == "value_int") return std::vector<double>{double(a.i())};
      if (a.name() == "value_floats") return std::vector<double>(a.floats().begin(), a.floats().end());
      if (a.name() == "value_ints") return std::vector<double>(a.ints().begin(), a.ints().end());
    } catch (const Error&) {
    }
    return std::nullopt;
  }
  static std::vector<double> as_doubles(const Const& c) {
    std::vector<double> r;
    for (int64_t k = 0; k < c.size(); ++k) r.push_back(c.at(size_t(k)));
    return r;
  }
  std::optional<double> scalar(const std::string& t) const {
    const auto v = values(t);
    if (!v || v->size() != 1) return std::nullopt;
    return (*v)[0];
  }
  // A rank-0 constant's value (Python scalars in torch.onnx exports), else nullopt: a rank-0
  // operand never changes the other operand's shape.
  std::optional<double> rank0(const std::string& t) const {
    if (const auto it = init_.find(t); it != init_.end()) return it->second->dims_size() == 0 ? scalar(t) : std::nullopt;
    const NodeProto* c = producer(t, "Constant");
    if (!c || c->attribute_size() != 1) return std::nullopt;
    const auto& a = c->attribute(0);
    if ((a.name() == "value" && a.t().dims_size() == 0) || a.name() == "value_float" || a.name() == "value_int")
      return scalar(t);
    return std::nullopt;
  }
  static const ::onnx::AttributeProto* attr(const NodeProto& n, const char* name) {
    for (const auto& a : n.attribute())
      if (a.name() == name) return &a;
    return nullptr;
  }
  static int64_t attr_i(const NodeProto& n, const char* name, int64_t def) {
    const auto* a = attr(n, name);
    return a ? a->i() : def;
  }
  // The one reduction axis of a keepdims ReduceMax / ReduceSum (attribute or, from the opset that
  // moved it, input 1), else nullopt.
  std::optional<int64_t> one_axis(const NodeProto& n) const {
    if (attr_i(n, "keepdims", 1) != 1) return std::nullopt;
    std::vector<int64_t> axes;
    if (const auto* a = attr(n, "axes")) axes.assign(a->ints().begin(), a->ints().end());
    else if (n.input_size() > 1 && !n.input(1).empty()) {
      const auto v = values(n.input(1));
      if (!v) return std::nullopt;
      for (double x : *v) axes.push_back(int64_t(x));
    }
    if (axes.size() != 1) return std::nullopt;
    return axes[0];
  }

  std::string fresh(const std::string& base) {
    std::string n = base;
    for (int k = 1; names_.count(n); ++k) n = base + "_" + std::to_string(k);
    names_.insert(n);
    return n;
  }

  // Node i becomes `op(inputs)` with the same outputs; inputs no longer read drop their producers
  // when those are left unread.
  void replace(size_t i, const std::string& op, const std::vector<std::string>& inputs,
               const std::vector<std::pair<std::string, float>>& float_attrs = {}, int64_t axis = INT64_MIN) {
    NodeProto& n = nodes_[i];
    const std::vector<std::string> old(n.input().begin(), n.input().end());
    n.set_op_type(op);
    n.clear_input();
    n.clear_attribute();
    for (const auto& in : inputs) {
      n.add_input(in);
      ++readers_[in];
    }
    for (const auto& [k, v] : float_attrs) {
      auto* a = n.add_attribute();
      a->set_name(k);
      a->set_type(::onnx::AttributeProto::FLOAT);
      a->set_f(v);
    }
    if (axis != INT64_MIN) {
      auto* a = n.add_attribute();
      a->set_name("axis");
      a->set_type(::onnx::AttributeProto::INT);
      a->set_i(axis);
    }
    for (const auto& in : old) unread(in);
  }
  void unread(const std::string& t) {
    if (--readers_[t] > 0) return;
    const auto it = prod_.find(t);
    if (it == prod_.end() || removed_[size_t(it->second)]) return;
    const NodeProto& p = nodes_[size_t(it->second)];
    for (const auto& o : p.output())
      if (reads(o) > 0) return;
    removed_[size_t(it->second)] = true;
    for (const auto& in : p.input()) unread(in);
  }

  // The lower clip bound (input 1 from opset 11, attribute 'min' before), else nullopt.
  std::optional<double> clip_bound(const NodeProto& c, int k, const char* attr_name, double def) const {
    if (c.input_size() > k && !c.input(k).empty()) return scalar(c.input(k));
    if (const auto* a = attr(c, attr_name)) return double(a->f());
    return def;
  }

  bool relu_clip(size_t i) {
    const NodeProto& c = nodes_[i];
    const auto lo = clip_bound(c, 1, "min", -INFINITY);
    const NodeProto* r = producer(c.input(0), "Relu");
    if (!lo || !(*lo >= 0.0) || !r) return false;
    NodeProto& m = nodes_[i];
    const std::string old = m.input(0);
    m.set_input(0, r->input(0));
    ++readers_[r->input(0)];
    unread(old);
    return true;
  }

  // The other input of a two-input node when one of them is `t`, else "".
  static std::string other(const NodeProto& n, const std::string& t) {
    if (n.input_size() != 2) return {};
    if (n.input(0) == t) return n.input(1);
    if (n.input(1) == t) return n.input(0);
    return {};
  }

  bool lerp_where(size_t i) {
    const NodeProto& w = nodes_[i];
    if (w.input_size() != 3) return false;
    const NodeProto* less = producer(w.input(0), "Less");
    if (!less || less->input_size() != 2 || !near(scalar(less->input(1)).value_or(NAN), 0.5)) return false;
    const std::string& wt = less->input(0);
    // X = Add(s, Mul(w, D)), D = Sub(e, s)
    const NodeProto* add = producer(w.input(1), "Add");
    if (!add || add->input_size() != 2) return false;
    for (int k = 0; k < 2; ++k) {
      const std::string& s = add->input(k);
      const NodeProto* mul = producer(add->input(1 - k), "Mul");
      if (!mul) continue;
      const std::string d = other(*mul, wt);
      const NodeProto* diff = d.empty() ? nullptr : producer(d, "Sub");
      if (!diff || diff->input(1) != s) continue;
      const std::string& e = diff->input(0);
      // Y = Sub(e, Mul(D, Sub(1, w)))
      const NodeProto* sub = producer(w.input(2), "Sub");
      if (!sub || sub->input(0) != e) return false;
      const NodeProto* mul2 = producer(sub->input(1), "Mul");
      if (!mul2) return false;
      const std::string om = other(*mul2, d);
      const NodeProto* one_minus = om.empty() ? nullptr : producer(om, "Sub");
      if (!one_minus || one_minus->input(1) != wt || !near(scalar(one_minus->input(0)).value_or(NAN), 1.0)) return false;
      replace(i, "Identity", {w.input(1)});
      return true;
    }
    return false;
  }

  bool softmax(size_t i) {
    const NodeProto& dv = nodes_[i];
    if (dv.input_size() != 2) return false;
    const NodeProto* ex = producer(dv.input(0), "Exp");
    const NodeProto* sum = producer(dv.input(1), "ReduceSum");
    if (!ex || !sum || sum->input(0) != dv.input(0) || reads(dv.input(0)) != 2) return false;
    const auto axis = one_axis(*sum);
    if (!axis || (opset_ < 13 && *axis != -1)) return false;
    std::string x = ex->input(0);
    if (const NodeProto* sub = producer(x, "Sub")) {
      const NodeProto* mx = producer(sub->input(1), "ReduceMax");
      if (mx && mx->input(0) == sub->input(0) && one_axis(*mx) == axis) x = sub->input(0);
    }
    replace(i, "Softmax", {x}, {}, *axis);
    return true;
  }

  // Mul(x, 1) / Mul(1, x) / Div(x, 1) with a rank-0 1 -> Identity(x) (torch.onnx writes `1.0 / t`
  // as Reciprocal(t) * 1)
  bool times_one(size_t i) {
    const NodeProto& n = nodes_[i];
    if (n.input_size() != 2) return false;
    for (int k = 0; k < 2; ++k) {
      if (k == 0 && n.op_type() == "Div") continue;
      const auto v = rank0(n.input(k));
      if (!v || *v != 1.0 || rank0(n.input(1 - k))) continue;
      replace(i, "Identity", {n.input(1 - k)});
      return true;
    }
    return false;
  }

  bool sigmoid(size_t i) {
    const NodeProto& r = nodes_[i];
    std::string den;
    if (r.op_type() == "Reciprocal") den = r.input(0);
    else if (r.input_size() == 2 && near(scalar(r.input(0)).value_or(NAN), 1.0)) den = r.input(1);
    const NodeProto* add = den.empty() ? nullptr : producer(den, "Add");
    if (!add || add->input_size() != 2) return false;
    for (int k = 0; k < 2; ++k) {
      const NodeProto* ex = producer(add->input(k), "Exp");
      const NodeProto* neg = ex ? producer(ex->input(0), "Neg") : nullptr;
      if (!neg || !near(scalar(add->input(1 - k)).value_or(NAN), 1.0)) continue;
      replace(i, "Sigmoid", {neg->input(0)});
      return true;
    }
    return false;
  }

  // x * Clip(x + 3, 0, 6) / 6: from the Clip up a chain of single-reader Mul / Div nodes whose
  // other operands are scalars or x (possibly itself scaled), to the first node where x has been
  // multiplied in once and the scalars make 1/6.
  bool hardswish(size_t ci) {
    const NodeProto& c = nodes_[ci];
    if (!near(clip_bound(c, 1, "min", -INFINITY).value_or(NAN), 0.0) ||
        !near(clip_bound(c, 2, "max", INFINITY).value_or(NAN), 6.0))
      return false;
    const NodeProto* add = producer(c.input(0), "Add");
    if (!add || add->input_size() != 2) return false;
    std::string x;
    for (int k = 0; k < 2; ++k)
      if (near(scalar(add->input(1 - k)).value_or(NAN), 3.0) && !scalar(add->input(k))) x = add->input(k);
    if (x.empty()) return false;
    double factor = 1.0;
    int xs = 0;
    std::string cur = c.output(0);
    for (int steps = 0; steps < 8; ++steps) {
      if (reads(cur) != 1) return false;
      int ri = -1;
      for (size_t j = 0; j < nodes_.size() && ri < 0; ++j)
        if (!removed_[j])
          for (const auto& in : nodes_[j].input())
            if (in == cur) ri = int(j);
      if (ri < 0) return false;
      const NodeProto& n = nodes_[size_t(ri)];
      if (n.op_type() != "Mul" && n.op_type() != "Div") return false;
      const std::string side = other(n, cur);
      if (side.empty() || (n.op_type() == "Div" && n.input(0) != cur)) return false;
      const bool div = n.op_type() == "Div";
      if (const auto s = scalar(side)) {
        if (*s == 0.0) return false;
        factor *= div ? 1.0 / *s : *s;
      } else if (div) {
        return false;
      } else if (side == x) {
        ++xs;
      } else {
        // x scaled: Mul(x, c) or Div(x, c)
        const auto it = prod_.find(side);
        if (it == prod_.end()) return false;
        const NodeProto& sn = nodes_[size_t(it->second)];
        if ((sn.op_type() != "Mul" && sn.op_type() != "Div") || sn.input_size() != 2 || reads(side) != 1) return false;
        const std::string& a = sn.input(0);
        const std::string& b = sn.input(1);
        std::optional<double> s;
        if (a == x && (s = scalar(b))) factor *= sn.op_type() == "Div" ? 1.0 / *s : *s;
        else if (sn.op_type() == "Mul" && b == x && (s = scalar(a))) factor *= *s;
        else return false;
        ++xs;
      }
      cur = n.output(0);
      if (xs > 1) return false;
      if (xs == 1 && near(factor, 1.0 / 6.0)) {
        NodeProto hs;
        hs.set_op_type("HardSigmoid");
        hs.set_name(n.name() + "/hardsigmoid");
        const std::string ho = fresh(cur + "/hardsigmoid");
        hs.add_input(x);
        ++readers_[x];
        hs.add_output(ho);
        auto* al = hs.add_attribute();
        al->set_name("alpha");
        al->set_type(::onnx::AttributeProto::FLOAT);
        al->set_f(1.f / 6.f);
        auto* be = hs.add_attribute();
        be->set_name("beta");
        be->set_type(::onnx::AttributeProto::FLOAT);
        be->set_f(0.5f);
        before_[size_t(ri)].push_back(hs);
        readers_[ho] = 1;
        replace(size_t(ri), "Mul", {x, ho});
        return true;
      }
    }
    return false;
  }
};

}  // namespace

std::vector<::onnx::NodeProto> rewrite_exporter_forms(const ::onnx::GraphProto& g, int opset,
                                                      const std::filesystem::path& ext_dir,
                                                      std::map<std::string, int>& counts) {
  return Forms(g, opset, ext_dir).run(counts);
}

}  // namespace vilrt::onnx::detail
