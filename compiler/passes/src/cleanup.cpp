// Dead-code elimination, no-op removal, constant folding, CSE, reshape-chain collapsing.
#include <cstring>
#include <functional>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_map>

#include "graph_util.h"
#include "vilrt/error.h"
#include "vilrt/reference/kernels.h"

namespace vilrt::compiler {

using ir::OpType;
using namespace detail;

int remove_unreachable(ir::Graph& g, PassContext& ctx) {
  std::set<std::string> live(g.outputs.begin(), g.outputs.end());
  live.insert(g.training_outputs.begin(), g.training_outputs.end());
  std::vector<bool> keep(g.nodes.size(), false);
  for (size_t i = g.nodes.size(); i-- > 0;) {  // reverse topological order: readers before producers
    const ir::Node& nd = g.nodes[i];
    keep[i] = std::any_of(nd.outputs.begin(), nd.outputs.end(), [&](const std::string& o) { return live.count(o) != 0; });
    if (keep[i]) live.insert(nd.inputs.begin(), nd.inputs.end());
  }
  std::vector<ir::Node> nodes;
  for (size_t i = 0; i < g.nodes.size(); ++i)
    if (keep[i]) nodes.push_back(std::move(g.nodes[i]));
  const size_t removed = g.nodes.size() - nodes.size();
  g.nodes = std::move(nodes);
  if (removed) ctx.note(fmt::format("removed {} nodes whose outputs nothing reads", removed));
  int n = int(removed);
  for (auto it = g.weights.begin(); it != g.weights.end();) {
    if (live.count(it->first)) {
      ++it;
      continue;
    }
    ctx.note(fmt::format("removed unused weight '{}' ({})", it->first, shape_str(it->second.shape)));
    it = g.weights.erase(it);
    ++n;
  }
  return n;
}

int eliminate_dead_code(ir::Graph& g, PassContext& ctx) {
  int n = 0;
  std::vector<bool> dead(g.nodes.size(), false);
  for (size_t i = 0; i < g.nodes.size(); ++i)
    if (g.nodes[i].training_only) {
      dead[i] = true;
      ++n;
      ctx.note(fmt::format("removed training-only node '{}' ({})", g.nodes[i].name, ir::op_name(g.nodes[i].op)));
    }
  for (const auto& t : g.training_outputs) ctx.note(fmt::format("dropped training output '{}'", t));
  g.training_outputs.clear();
  compact(g, dead);
  n += remove_unreachable(g, ctx);
  ir::infer_shapes(g);
  return n;
}

namespace {

// Removes node i computing y = x (one input, same shape): readers of y read x. When y is a graph
// output, x's producer is renamed to y instead. Returns false if neither is possible.
bool bypass(ir::Graph& g, const Index& ix, size_t i, std::vector<bool>& dead) {
  const ir::Node& n = g.nodes[i];
  const std::string x = n.inputs[0], y = n.outputs[0];
  if (!ix.outputs.count(y)) {
    rename_uses(g, y, x);
    dead[i] = true;
    return true;
  }
  const int64_t p = ix.prod_index(x);
  if (p < 0 || ix.outputs.count(x) || dead[size_t(p)]) return false;
  for (auto& o : g.nodes[size_t(p)].outputs)
    if (o == x) o = y;
  rename_uses(g, x, y);
  dead[i] = true;
  return true;
}

}  // namespace

int eliminate_noops(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::vector<bool> dead(gr.nodes.size(), false);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const auto& nd = gr.nodes[i];
      if (nd.op != OpType::Identity && nd.op != OpType::Dropout) continue;
      const std::string desc = fmt::format("removed {} '{}'", ir::op_name(nd.op), nd.name);
      if (bypass(gr, ix, i, dead)) {
        ctx.note(desc);
        ++n;
        break;  // the index is stale after a rename; next round
      }
    }
    compact(gr, dead);
    return n;
  });
}

namespace {

// Element count of s, or -1 when it exceeds `limit` (or int64).
int64_t bounded_numel(const Shape& s, int64_t limit) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d < 0 || (d > 0 && n > limit / d)) return -1;
    n *= d;
  }
  return n;
}

}  // namespace

int fold_constants(ir::Graph& g, PassContext& ctx, const FoldOptions& opts) {
  std::set<std::string> outputs(g.outputs.begin(), g.outputs.end());
  outputs.insert(g.training_outputs.begin(), g.training_outputs.end());
  std::vector<ir::Node> kept;
  kept.reserve(g.nodes.size());
  int n = 0;
  for (auto& nd : g.nodes) {  // graph order: a folded output is a weight for the nodes after it
    bool all_const = !nd.training_only && nd.outputs.size() == 1 && (opts.fold_graph_outputs || !outputs.count(nd.outputs[0]));
    bool any = false;
    std::vector<const Tensor*> ins;
    for (const auto& in : nd.inputs) {
      if (!all_const) break;
      if (in.empty()) { ins.push_back(nullptr); continue; }
      auto w = g.weights.find(in);
      if (w == g.weights.end()) all_const = false;
      else { ins.push_back(&w->second); any = true; }
    }
    if (!all_const || !any) { kept.push_back(std::move(nd)); continue; }
    std::vector<std::optional<Shape>> shapes;
    for (const Tensor* t : ins) shapes.emplace_back(t ? std::optional<Shape>(t->shape) : std::nullopt);
    const auto& schema = ir::op_schema(nd.op);
    const auto os = schema.infer(nd, shapes);
    if (bounded_numel(os.at(0), opts.max_elements) < 0 || (opts.max_macs > 0 && schema.macs && schema.macs(nd, shapes, os) > opts.max_macs)) {
      kept.push_back(std::move(nd));
      continue;
    }
    auto out = ref::run_node(nd, ins);
    ctx.note(fmt::format("folded {} '{}' into constant '{}' {}", ir::op_name(nd.op), nd.name, nd.outputs[0], shape_str(out[0].shape)));
    g.weights[nd.outputs[0]] = std::move(out[0]);
    ++n;
  }
  g.nodes = std::move(kept);
  ir::infer_shapes(g);
  return n;
}

int fold_constants(ir::Graph& g, PassContext& ctx) { return fold_constants(g, ctx, FoldOptions{}); }

namespace {

std::string attrs_key(const ir::Attrs& a) {
  std::string k;
  for (const auto& [name, v] : a) {
    k += name + "=";
    if (auto* p = std::get_if<int64_t>(&v)) k += std::to_string(*p);
    else if (auto* p = std::get_if<float>(&v)) k += fmt::format("{:a}", *p);
    else if (auto* p = std::get_if<std::vector<int64_t>>(&v)) for (auto x : *p) k += std::to_string(x) + ",";
    else if (auto* p = std::get_if<std::vector<float>>(&v)) for (auto x : *p) k += fmt::format("{:a},", x);
    else if (auto* p = std::get_if<std::string>(&v)) k += "'" + *p + "'";
    k += ";";
  }
  return k;
}

}  // namespace

int eliminate_common_subexpressions(ir::Graph& g, PassContext& ctx) {
  int n = 0;
  // identical weights (same shape and bytes): keep the first by name
  std::unordered_map<size_t, std::vector<std::string>> by_hash;
  std::vector<std::pair<std::string, std::string>> dup_w;
  for (const auto& [name, t] : g.weights) {
    const size_t h = std::hash<std::string_view>()(std::string_view(reinterpret_cast<const char*>(t.data.data()), t.data.size() * sizeof(float))) ^
                     std::hash<std::string>()(shape_str(t.shape));
    auto& bucket = by_hash[h];
    std::string same;
    for (const auto& other : bucket) {
      const Tensor& o = g.weights.at(other);
      if (o.shape == t.shape && o.data == t.data) { same = other; break; }
    }
    if (same.empty()) bucket.push_back(name);
    else dup_w.emplace_back(name, same);
  }
  for (const auto& [dup, keep] : dup_w) {
    if (std::find(g.outputs.begin(), g.outputs.end(), dup) != g.outputs.end()) continue;
    rename_uses(g, dup, keep);
    g.weights.erase(dup);
    ctx.note(fmt::format("weight '{}' is identical to '{}'", dup, keep));
    ++n;
  }
  n += fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::unordered_map<std::string, size_t> seen;
    std::vector<bool> dead(gr.nodes.size(), false);
    int k = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      const auto& nd = gr.nodes[i];
      std::string key = std::string(ir::op_name(nd.op)) + (nd.training_only ? "!T|" : "|");
      for (const auto& in : nd.inputs) key += in + ",";
      key += "|" + attrs_key(nd.attrs);
      auto [it, inserted] = seen.emplace(key, i);
      if (inserted) continue;
      const auto& first = gr.nodes[it->second];
      bool ok = first.outputs.size() == nd.outputs.size();
      for (const auto& o : nd.outputs) ok &= !ix.outputs.count(o);
      if (!ok) continue;
      ctx.note(fmt::format("'{}' ({}) computes the same as '{}'", nd.name, ir::op_name(nd.op), first.name));
      for (size_t o = 0; o < nd.outputs.size(); ++o) rename_uses(gr, nd.outputs[o], first.outputs[o]);
      dead[i] = true;
      ++k;
    }
    compact(gr, dead);
    return k;
  });
  return n;
}

int collapse_reshapes(ir::Graph& g, PassContext& ctx) {
  return fixpoint(g, [&](ir::Graph& gr) {
    Index ix(gr);
    std::vector<bool> dead(gr.nodes.size(), false);
    int n = 0;
    for (size_t i = 0; i < gr.nodes.size(); ++i) {
      auto& nd = gr.nodes[i];
      if (nd.op == OpType::Transpose) {
        const Shape& xs = gr.shape_of(nd.inputs[0]);
        std::vector<int64_t> perm = nd.attr_ints("perm");
        if (perm.empty()) for (int64_t d = int64_t(xs.size()) - 1; d >= 0; --d) perm.push_back(d);
        std::vector<int64_t> kept;
        for (int64_t p : perm) {
          const int64_t a = p < 0 ? p + int64_t(xs.size()) : p;
          if (xs[size_t(a)] != 1) kept.push_back(a);
        }
        if (std::is_sorted(kept.begin(), kept.end())) {
          const Shape os = gr.shape_of(nd.outputs[0]);
          ctx.note(fmt::format("Transpose '{}' only moves size-1 dims: now a Reshape to {}", nd.name, shape_str(os)));
          nd.op = OpType::Reshape;
          nd.attrs = {{"shape", os}};
          ++n;
        }
        continue;
      }
      if (nd.op != OpType::Reshape && nd.op != OpType::Flatten) continue;
      const Shape os = gr.shape_of(nd.outputs[0]);
      if (nd.op == OpType::Flatten || nd.attr_ints("shape") != os) {  // explicit target shape
        const bool was_flatten = nd.op == OpType::Flatten;
        nd.op = OpType::Reshape;
        nd.attrs = {{"shape", os}};
        if (was_flatten) {
          ctx.note(fmt::format("Flatten '{}' is a Reshape to {}", nd.name, shape_str(os)));
          ++n;
        }
      }
      if (const ir::Node* p = ix.prod(nd.inputs[0]); p && (p->op == OpType::Reshape || p->op == OpType::Flatten)) {
        ctx.note(fmt::format("Reshape '{}' reads Reshape '{}': chain collapsed", nd.name, p->name));
        nd.inputs[0] = p->inputs[0];
        ++n;
        break;  // index stale
      }
      if (gr.shape_of(nd.inputs[0]) == os && bypass(gr, ix, i, dead)) {
        ctx.note(fmt::format("Reshape '{}' keeps the shape {}: removed", nd.name, shape_str(os)));
        ++n;
        break;
      }
    }
    compact(gr, dead);
    return n;
  });
}

}  // namespace vilrt::compiler
