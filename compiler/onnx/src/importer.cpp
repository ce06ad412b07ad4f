// The import driver: model checks, initializers, graph inputs, two passes over the nodes (static
// checks of every node, then import with constant folding), outputs, IR clean-up, verify.
#include "vilrt/onnx/importer.h"

#include <algorithm>
#include <cctype>
#include <fstream>

#include <onnx/onnx_pb.h>

#include "forms.h"
#include "op_table.h"
#include "passes.h"
#include "proto.h"
#include "vilrt/ir/serialize.h"

namespace vilrt::onnx {

using namespace detail;

namespace {

constexpr int kMinOpset = 11, kMaxOpset = 17;

struct Problem {
  size_t order;  // sort key: inputs first, then node index
  ErrorCategory category;
  std::string line;
};

std::string node_label(size_t i, const ::onnx::NodeProto& n) {
  return fmt::format("node {} '{}' ({})", i, n.name(), n.op_type());
}

int default_opset(const ::onnx::ModelProto& m, const std::string& origin) {
  int opset = -1;
  for (const auto& o : m.opset_import())
    if (o.domain().empty() || o.domain() == "ai.onnx") opset = int(o.version());
  if (opset < 0) {
    if (m.ir_version() < 3) opset = 1;  // pre-opset_import models
    else fail(ErrorCategory::InvalidModel, "'{}' imports no opset of the default ONNX domain", origin);
  }
  if (opset < kMinOpset || opset > kMaxOpset)
    fail(ErrorCategory::Unsupported, "'{}' uses ONNX opset {}; vilrt imports opsets {}..{} (re-export with opset_version={})",
         origin, opset, kMinOpset, kMaxOpset, opset < kMinOpset ? 13 : 17);
  return opset;
}

// Graph input shape: declared static dims, or the override.
bool input_shape(const ::onnx::ValueInfoProto& vi, const ImportOptions& opts, Shape& out, std::vector<Problem>& probs,
                 size_t order) {
  const auto ov = opts.input_shapes.find(vi.name());
  if (!vi.type().has_tensor_type()) {
    probs.push_back({order, ErrorCategory::Unsupported, fmt::format("graph input '{}': only tensor inputs are supported", vi.name())});
    return false;
  }
  const auto& tt = vi.type().tensor_type();
  if (tt.elem_type() != kFloat) {
    probs.push_back({order, ErrorCategory::Unsupported,
                     fmt::format("graph input '{}': dtype {} is not supported (float32 only)", vi.name(), dtype_name(tt.elem_type()))});
    return false;
  }
  if (ov != opts.input_shapes.end()) {
    if (tt.has_shape() && tt.shape().dim_size() != int(ov->second.size())) {
      probs.push_back({order, ErrorCategory::InvalidArgument,
                       fmt::format("graph input '{}': the given shape {} has rank {}, the model declares rank {}", vi.name(),
                                   shape_str(ov->second), ov->second.size(), tt.shape().dim_size())});
      return false;
    }
    for (int64_t d : ov->second)
      if (d < 1 || d > (int64_t(1) << 31)) {
        probs.push_back({order, ErrorCategory::InvalidArgument,
                         fmt::format("graph input '{}': the given shape {} has an invalid dim", vi.name(), shape_str(ov->second))});
        return false;
      }
    if (tt.has_shape())
      for (int k = 0; k < tt.shape().dim_size(); ++k) {
        const auto& d = tt.shape().dim(k);
        if (d.has_dim_value() && d.dim_value() > 0 && d.dim_value() != ov->second[size_t(k)]) {
          probs.push_back({order, ErrorCategory::InvalidArgument,
                           fmt::format("graph input '{}': the given shape {} differs from the static dim {} = {}", vi.name(),
                                       shape_str(ov->second), k, d.dim_value())});
          return false;
        }
      }
    out = ov->second;
    return true;
  }
  if (!tt.has_shape()) {
    probs.push_back({order, ErrorCategory::Unsupported,
                     fmt::format("graph input '{}' has no shape; give one with ImportOptions::input_shapes (like trtexec "
                                 "--shapes={}:1x3x384x1248)", vi.name(), vi.name())});
    return false;
  }
  bool ok = true;
  out.clear();
  for (int k = 0; k < tt.shape().dim_size(); ++k) {
    const auto& d = tt.shape().dim(k);
    if (d.has_dim_value() && d.dim_value() > 0 && d.dim_value() <= (int64_t(1) << 31)) {
      out.push_back(d.dim_value());
      continue;
    }
    const std::string what = d.has_dim_param() ? fmt::format("'{}'", d.dim_param())
                                               : (d.has_dim_value() ? std::to_string(d.dim_value()) : "unknown");
    probs.push_back({order, ErrorCategory::Unsupported,
                     fmt::format("graph input '{}': dim {} is dynamic ({}); vilrt needs static shapes — give one with "
                                 "ImportOptions::input_shapes (like trtexec --shapes={}:...)", vi.name(), k, what, vi.name())});
    ok = false;
  }
  if (ok && out.size() > 8) {
    probs.push_back({order, ErrorCategory::Unsupported, fmt::format("graph input '{}' has rank {} (at most 8)", vi.name(), out.size())});
    ok = false;
  }
  if (ok) {
    try {
      checked_numel(out, int64_t(1) << 40);
    } catch (const ConstError& e) {
      probs.push_back({order, ErrorCategory::Unsupported, fmt::format("graph input '{}': {}", vi.name(), e.msg)});
      ok = false;
    }
  }
  return ok;
}

void check_attrs(const NodeCtx& n, const OpEntry& e) {
  for (const auto& a : n.node.attribute()) {
    const bool known = std::any_of(e.attrs.begin(), e.attrs.end(), [&](const char* k) { return a.name() == k; });
    if (!known) unsupported("attribute '{}' is not supported", a.name());
  }
}

ir::Graph import_model(const ::onnx::ModelProto& m, const std::string& origin, const ImportOptions& opts,
                       const std::filesystem::path& ext_dir) {
  const int opset = default_opset(m, origin);
  const auto& gp = m.graph();
  ir::Graph g;
  g.name = gp.name();
  g.producer = m.producer_name() + (m.producer_version().empty() ? "" : " " + m.producer_version());
  g.metadata["source"] = "onnx";
  g.metadata["onnx.opset"] = std::to_string(opset);
  g.metadata["onnx.ir_version"] = std::to_string(m.ir_version());
  if (!m.doc_string().empty()) g.metadata["onnx.doc_string"] = m.doc_string().substr(0, 256);
  for (const auto& p : m.metadata_props()) g.metadata["onnx.meta." + p.key()] = p.value();

  Context ctx(g);
  ctx.external_dir = ext_dir;
  std::vector<Problem> probs;

  // Other exporters' forms (torch.lerp's Where, a written-out softmax / sigmoid, ReLU6 HardSwish)
  // rewritten to the ops that mean the same (forms.h); node i below is nodes[i].
  std::map<std::string, int> form_counts;
  const std::vector<::onnx::NodeProto> nodes = rewrite_exporter_forms(gp, opset, ext_dir, form_counts);
  for (const auto& [form, count] : form_counts) g.metadata["onnx.forms." + form] = std::to_string(count);

  // Reserve every ONNX tensor name so that importer-made names never collide.
  for (const auto& t : gp.initializer()) ctx.reserve_name(t.name());
  for (const auto& vi : gp.input()) ctx.reserve_name(vi.name());
  for (const auto& n : nodes)
    for (const auto& o : n.output()) ctx.reserve_name(o);

  for (int k = 0; k < gp.sparse_initializer_size(); ++k) {
    const auto& sp = gp.sparse_initializer(k);
    probs.push_back({size_t(k), ErrorCategory::Unsupported, fmt::format("sparse initializer '{}' is not supported", sp.values().name())});
    ctx.poison(sp.values().name());
  }
  for (int k = 0; k < gp.initializer_size(); ++k) {
    const auto& t = gp.initializer(k);
    try {
      ctx.set_const(t.name(), read_tensor(t, ext_dir));
    } catch (const Error& e) {
      if (e.category() == ErrorCategory::Io) throw Error(e.category(), fmt::format("'{}': {}", origin, e.message()));
      probs.push_back({size_t(k), e.category(), fmt::format("initializer '{}': {}", t.name(), e.message())});
      ctx.poison(t.name());
    }
  }
  for (const auto& kv : opts.input_shapes) {
    const std::string& nm = kv.first;
    const bool found = std::any_of(gp.input().begin(), gp.input().end(), [&](const auto& vi) { return vi.name() == nm; });
    if (!found) fail(ErrorCategory::InvalidArgument, "'{}': ImportOptions::input_shapes names '{}', which is not a graph input", origin, nm);
  }
  for (const auto& vi : gp.input()) {
    if (ctx.find(vi.name())) continue;  // an initializer listed as input (IR < 4): a constant
    Shape s;
    if (input_shape(vi, opts, s, probs, 0)) {
      g.add_input(vi.name(), s);
      ctx.set_data(vi.name(), vi.name(), s);
    } else {
      ctx.poison(vi.name());
    }
  }

  // Phase 1: static checks of every node, so that all unsupported nodes are listed at once.
  const size_t nn = nodes.size();
  std::vector<const OpEntry*> entry(nn, nullptr);
  std::vector<std::string> names(nn);
  for (size_t i = 0; i < nn; ++i) {
    const auto& node = nodes[i];
    names[i] = node.name().empty() ? fmt::format("{}_{}", node.op_type(), i) : node.name();
    const size_t order = 1 + i;
    if (!node.domain().empty() && node.domain() != "ai.onnx") {
      probs.push_back({order, ErrorCategory::Unsupported,
                       fmt::format("{}: op domain '{}' is not supported (custom op)", node_label(i, node), node.domain())});
      continue;
    }
    const OpEntry* e = find_op(node.op_type());
    if (!e) {
      probs.push_back({order, ErrorCategory::Unsupported, fmt::format("{}: op type '{}' is not supported", node_label(i, node), node.op_type())});
      continue;
    }
    if (opset < e->min_opset) {
      probs.push_back({order, ErrorCategory::InvalidModel,
                       fmt::format("{}: {} does not exist in opset {} (from opset {})", node_label(i, node), e->op, opset, e->min_opset)});
      continue;
    }
    NodeCtx nc(ctx, node, i, opset, names[i]);
    try {
      check_attrs(nc, *e);
      if (e->check) e->check(nc);
      entry[i] = e;
    } catch (const NodeError& err) {
      probs.push_back({order, err.category, fmt::format("{}: {}", node_label(i, node), err.msg)});
    }
  }

  // Phase 2: import in order (ONNX graphs are topologically sorted).
  for (size_t i = 0; i < nn; ++i) {
    const auto& node = nodes[i];
    const size_t order = 1 + i;
    auto poison_outputs = [&] { for (const auto& o : node.output()) ctx.poison(o); };
    if (!entry[i]) { poison_outputs(); continue; }
    bool skip = false;
    for (const auto& in : node.input()) {
      if (in.empty()) continue;
      const Value* v = ctx.find(in);
      if (!v) {
        probs.push_back({order, ErrorCategory::InvalidModel,
                         fmt::format("{}: input '{}' is not a graph input, an initializer or the output of an earlier node",
                                     node_label(i, node), in)});
        skip = true;
        break;
      }
      if (v->kind == Value::Poisoned) { skip = true; break; }
    }
    if (skip) { poison_outputs(); continue; }
    NodeCtx nc(ctx, node, i, opset, names[i]);
    const size_t nodes_before = g.nodes.size();
    try {
      entry[i]->import(nc);
      for (const auto& o : node.output())
        if (!o.empty() && !ctx.find(o) && &o == &node.output(0))
          throw NodeError{ErrorCategory::Internal, "importer did not define output 0"};
    } catch (const NodeError& err) {
      probs.push_back({order, err.category, fmt::format("{}: {}", node_label(i, node), err.msg)});
      g.nodes.resize(nodes_before);
      poison_outputs();
    } catch (const ConstError& err) {
      probs.push_back({order, ErrorCategory::InvalidModel, fmt::format("{}: {}", node_label(i, node), err.msg)});
      g.nodes.resize(nodes_before);
      poison_outputs();
    } catch (const Error& err) {
      probs.push_back({order, err.category(), fmt::format("{}: {}", node_label(i, node), err.message())});
      g.nodes.resize(nodes_before);
      poison_outputs();
    }
  }

  // Outputs.
  for (const auto& vi : gp.output()) {
    const Value* v = ctx.find(vi.name());
    if (!v) {
      probs.push_back({nn + 1, ErrorCategory::InvalidModel, fmt::format("graph output '{}' is not produced by any node", vi.name())});
      continue;
    }
    if (v->kind == Value::Poisoned) continue;
    std::string ir_name;
    try {
      ir_name = ctx.materialize(vi.name(), 0);
    } catch (const NodeError& err) {
      probs.push_back({nn + 1, err.category, fmt::format("graph output '{}': {}", vi.name(), err.msg)});
      continue;
    }
    const bool taken = g.is_weight(vi.name()) || g.is_input(vi.name()) ||
                       std::find(g.outputs.begin(), g.outputs.end(), vi.name()) != g.outputs.end();
    if (ir_name != vi.name() || taken) {
      // Aliased (Identity/Dropout), constant, or a graph input: give the output its own tensor.
      const std::string id = ctx.emit(ir::OpType::Identity, ctx.fresh(vi.name() + "/identity"), {ir_name}, {}, "");
      ir_name = id;
      if (!taken) {
        g.nodes.back().outputs[0] = vi.name();
        ir_name = vi.name();
      }
    }
    g.add_output(ir_name);
  }
  if (g.outputs.empty() && probs.empty())
    probs.push_back({nn + 1, ErrorCategory::InvalidModel, "the graph has no outputs"});

  if (!probs.empty()) {
    std::stable_sort(probs.begin(), probs.end(), [](const Problem& a, const Problem& b) { return a.order < b.order; });
    bool any_unsupported = false, any_arg = false;
    for (const auto& p : probs) {
      any_unsupported |= p.category == ErrorCategory::Unsupported;
      any_arg |= p.category == ErrorCategory::InvalidArgument;
    }
    std::string msg = fmt::format("'{}': cannot import {} node(s)/tensor(s):", origin, probs.size());
    for (const auto& p : probs) msg += "\n  " + p.line;
    throw Error(any_unsupported ? ErrorCategory::Unsupported : any_arg ? ErrorCategory::InvalidArgument : ErrorCategory::InvalidModel,
                msg);
  }

  try {
    ir::topo_sort(g);
    clean_up(g, opts.fold_constants, opts.fuse_patterns);
    if (opts.name_anonymous_weights) name_anonymous_weights(g);
    ir::verify(g);
  } catch (const Error& e) {
    throw Error(e.category() == ErrorCategory::Internal ? ErrorCategory::Internal : ErrorCategory::InvalidModel,
                fmt::format("'{}': imported graph fails verification: {}", origin, e.message()));
  }
  return g;
}

}  // namespace

ir::Graph import_onnx_bytes(std::span<const uint8_t> bytes, const std::string& origin, const ImportOptions& opts) {
  ::onnx::ModelProto m;
  parse_model(bytes, origin, m);
  return import_model(m, origin, opts, opts.external_data_dir);
}

ir::Graph import_onnx(const std::filesystem::path& file, const ImportOptions& opts) {
  const std::vector<uint8_t> bytes = ir::read_file_bytes(file);
  ::onnx::ModelProto m;
  parse_model(bytes, file.string(), m);
  std::filesystem::path dir = opts.external_data_dir;
  if (dir.empty()) {
    dir = file.parent_path();
    if (dir.empty()) dir = ".";
  }
  return import_model(m, file.string(), opts, dir);
}

bool looks_like_onnx(std::span<const uint8_t> b) {
  if (b.size() < 4 || ir::looks_like_vgraph(b)) return false;
  // ModelProto starts with field 1 (ir_version, varint): tag 0x08, a small value, then another
  // field tag of wire type 0 or 2 with a field number of ModelProto (2..8, 14, 20, 25).
  if (b[0] != 0x08 || b[1] == 0 || b[1] > 0x20) return false;
  const uint8_t tag = b[2];
  const int field = tag >> 3, wire = tag & 7;
  const bool known = (field >= 2 && field <= 8) || field == 14 || field == 20 || field == 25;
  return known && (wire == 0 || wire == 2);
}

bool is_onnx_file(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  std::ifstream f(file, std::ios::binary);
  uint8_t head[16] = {};
  f.read(reinterpret_cast<char*>(head), sizeof(head));
  const auto n = size_t(f.gcount());
  if (ir::looks_like_vgraph(std::span<const uint8_t>(head, n))) return false;
  return ext == ".onnx" || looks_like_onnx(std::span<const uint8_t>(head, n));
}

std::vector<std::string> supported_ops() {
  std::vector<std::string> r;
  for (const auto& e : op_table()) r.push_back(e.op);
  return r;
}

std::map<std::string, Shape> parse_shapes(const std::string& spec) {
  std::map<std::string, Shape> r;
  size_t pos = 0;
  while (pos <= spec.size()) {
    const size_t end = std::min(spec.find(',', pos), spec.size());
    const std::string item = spec.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) {
      if (end >= spec.size()) break;
      continue;
    }
    const size_t colon = item.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == item.size())
      fail(ErrorCategory::InvalidArgument, "shape spec '{}' is not NAME:DxDxD", item);
    Shape s;
    const std::string dims = item.substr(colon + 1);
    size_t p = 0;
    while (p <= dims.size()) {
      const size_t x = std::min(dims.find('x', p), dims.size());
      const std::string d = dims.substr(p, x - p);
      if (d.empty() || d.size() > 10 || !std::all_of(d.begin(), d.end(), [](char c) { return c >= '0' && c <= '9'; }))
        fail(ErrorCategory::InvalidArgument, "shape spec '{}': '{}' is not a positive dimension", item, d);
      s.push_back(std::stoll(d));
      if (s.back() < 1) fail(ErrorCategory::InvalidArgument, "shape spec '{}': dims must be >= 1", item);
      p = x + 1;
      if (x >= dims.size()) break;
    }
    r[item.substr(0, colon)] = s;
  }
  return r;
}

}  // namespace vilrt::onnx
