#include "vilrt/ir/serialize.h"

#include <algorithm>
#include <cstring>
#include <fstream>

#include "vgraph_generated.h"
#include "vilrt/error.h"

namespace vilrt::ir {
namespace {

[[noreturn]] void bad(const std::string& origin, const std::string& msg) {
  throw Error(ErrorCategory::InvalidModel, fmt::format("'{}': {}", origin, msg));
}

fb::DType to_fb(DType d) { return static_cast<fb::DType>(int(d)); }

flatbuffers::Offset<fb::Attribute> write_attr(flatbuffers::FlatBufferBuilder& b, const std::string& k,
                                              const AttrValue& v) {
  auto name = b.CreateString(k);
  flatbuffers::Offset<flatbuffers::Vector<int64_t>> ints;
  flatbuffers::Offset<flatbuffers::Vector<float>> floats;
  flatbuffers::Offset<flatbuffers::String> s;
  if (auto* p = std::get_if<std::vector<int64_t>>(&v)) ints = b.CreateVector(*p);
  if (auto* p = std::get_if<std::vector<float>>(&v)) floats = b.CreateVector(*p);
  if (auto* p = std::get_if<std::string>(&v)) s = b.CreateString(*p);
  fb::AttributeBuilder ab(b);
  ab.add_name(name);
  ab.add_kind(static_cast<fb::AttrKind>(v.index()));
  if (auto* p = std::get_if<int64_t>(&v)) ab.add_i(*p);
  if (auto* p = std::get_if<float>(&v)) ab.add_f(*p);
  if (!ints.IsNull()) ab.add_ints(ints);
  if (!floats.IsNull()) ab.add_floats(floats);
  if (!s.IsNull()) ab.add_s(s);
  return ab.Finish();
}

std::vector<flatbuffers::Offset<flatbuffers::String>> strings(flatbuffers::FlatBufferBuilder& b,
                                                              const std::vector<std::string>& v) {
  std::vector<flatbuffers::Offset<flatbuffers::String>> r;
  for (const auto& s : v) r.push_back(b.CreateString(s));
  return r;
}

std::string str(const flatbuffers::String* s) { return s ? s->str() : std::string(); }

}  // namespace

// Each sub-object is created in its own statement: the order of nested Create* calls inside one
// argument list is unspecified (GCC evaluates them right to left on x86-64 and left to right on
// aarch64), and it decides the layout. The statements follow the order x86-64 builds have always
// used (last argument first), so .vgraph files are the bytes they were, on every target.
std::vector<uint8_t> serialize(const Graph& g) {
  flatbuffers::FlatBufferBuilder b(1 << 20);
  std::vector<flatbuffers::Offset<fb::TensorInfo>> inputs;
  for (const auto& in : g.inputs) {
    const auto shape = b.CreateVector(in.shape);
    const auto name = b.CreateString(in.name);
    inputs.push_back(fb::CreateTensorInfo(b, name, to_fb(in.dtype), shape));
  }
  std::vector<flatbuffers::Offset<fb::Weight>> weights;
  for (const auto& [nm, w] : g.weights) {
    const size_t nbytes = w.data.size() * sizeof(float);
    b.ForceVectorAlignment(nbytes, sizeof(uint8_t), 16);  // 16-byte aligned payload
    const auto data = b.CreateVector(reinterpret_cast<const uint8_t*>(w.data.data()), nbytes);
    const auto shape = b.CreateVector(w.shape);
    const auto name = b.CreateString(nm);
    weights.push_back(fb::CreateWeight(b, name, fb::DType::F32, shape, data));
  }
  std::vector<flatbuffers::Offset<fb::Node>> nodes;
  for (const auto& n : g.nodes) {
    std::vector<flatbuffers::Offset<fb::Attribute>> attrs;
    for (const auto& [k, v] : n.attrs) attrs.push_back(write_attr(b, k, v));
    const auto attr_vec = b.CreateVector(attrs);
    const auto out_strs = strings(b, n.outputs);
    const auto outs = b.CreateVector(out_strs);
    const auto in_strs = strings(b, n.inputs);
    const auto ins = b.CreateVector(in_strs);
    const auto op = b.CreateString(op_name(n.op));
    const auto name = b.CreateString(n.name);
    nodes.push_back(fb::CreateNode(b, name, op, ins, outs, attr_vec, n.training_only));
  }
  std::vector<flatbuffers::Offset<fb::KeyValue>> meta;
  for (const auto& [k, v] : g.metadata) {
    const auto value = b.CreateString(v);
    const auto key = b.CreateString(k);
    meta.push_back(fb::CreateKeyValue(b, key, value));
  }
  const auto meta_vec = b.CreateVector(meta);
  const auto node_vec = b.CreateVector(nodes);
  const auto weight_vec = b.CreateVector(weights);
  const auto train_strs = strings(b, g.training_outputs);
  const auto train_vec = b.CreateVector(train_strs);
  const auto out_strs = strings(b, g.outputs);
  const auto out_vec = b.CreateVector(out_strs);
  const auto input_vec = b.CreateVector(inputs);
  const auto producer = b.CreateString(g.producer);
  const auto name = b.CreateString(g.name);
  auto root = fb::CreateGraph(b, g.ir_version, name, producer, input_vec, out_vec, train_vec, weight_vec, node_vec, meta_vec);
  fb::FinishGraphBuffer(b, root);
  return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
}

bool looks_like_vgraph(std::span<const uint8_t> bytes) {
  return bytes.size() >= 8 && flatbuffers::BufferHasIdentifier(bytes.data(), fb::GraphIdentifier());
}

Graph deserialize(std::span<const uint8_t> bytes, const std::string& origin) {
  if (bytes.size() < 8) bad(origin, fmt::format("file is {} bytes, too short to be a .vgraph", bytes.size()));
  if (!looks_like_vgraph(bytes)) bad(origin, "not a .vgraph file (identifier 'VGRF' missing)");
  flatbuffers::Verifier v(bytes.data(), bytes.size(), /*max_depth=*/64, /*max_tables=*/100'000'000);
  if (!fb::VerifyGraphBuffer(v))
    bad(origin, "flatbuffers verification failed (file truncated or corrupted)");
  const fb::Graph* f = fb::GetGraph(bytes.data());
  Graph g;
  g.ir_version = f->ir_version();
  if (g.ir_version == 0) bad(origin, "field 'ir_version' is missing");
  if (g.ir_version > kIrVersion)
    bad(origin, fmt::format("ir_version {} is newer than this build supports ({}); upgrade vilrt", g.ir_version, kIrVersion));
  g.name = str(f->name());
  g.producer = str(f->producer());
  if (f->inputs())
    for (size_t i = 0; i < f->inputs()->size(); ++i) {
      const auto* t = f->inputs()->Get(uint32_t(i));
      if (t->dtype() != fb::DType::F32)
        throw Error(ErrorCategory::Unsupported, fmt::format("'{}': input {} '{}' has dtype {}; only float32 inputs are supported", origin, i, t->name()->str(), int(t->dtype())));
      TensorInfo ti{t->name()->str(), DType::F32, {}};
      if (t->shape()) ti.shape.assign(t->shape()->begin(), t->shape()->end());
      g.inputs.push_back(std::move(ti));
    }
  if (f->outputs()) for (const auto* s : *f->outputs()) g.outputs.push_back(s->str());
  if (f->training_outputs()) for (const auto* s : *f->training_outputs()) g.training_outputs.push_back(s->str());
  if (f->weights())
    for (size_t i = 0; i < f->weights()->size(); ++i) {
      const auto* w = f->weights()->Get(uint32_t(i));
      const std::string nm = w->name()->str();
      if (w->dtype() != fb::DType::F32)
        throw Error(ErrorCategory::Unsupported, fmt::format("'{}': weight {} '{}' has dtype {}; only float32 weights are supported", origin, i, nm, int(w->dtype())));
      Shape shape;
      if (w->shape()) shape.assign(w->shape()->begin(), w->shape()->end());
      for (int64_t d : shape)
        if (d < 0 || d > (int64_t(1) << 31)) bad(origin, fmt::format("weight {} '{}': invalid shape {}", i, nm, shape_str(shape)));
      const size_t want = size_t(numel(shape)) * sizeof(float);
      const size_t have = w->data() ? w->data()->size() : 0;
      if (want != have)
        bad(origin, fmt::format("weight {} '{}': shape {} needs {} bytes, field 'data' has {}", i, nm, shape_str(shape), want, have));
      Tensor t(shape);
      if (want) std::memcpy(t.ptr(), w->data()->data(), want);
      if (!g.weights.emplace(nm, std::move(t)).second) bad(origin, fmt::format("weight {} '{}' appears twice", i, nm));
    }
  if (f->nodes())
    for (size_t i = 0; i < f->nodes()->size(); ++i) {
      const auto* fn = f->nodes()->Get(uint32_t(i));
      Node n;
      n.name = str(fn->name());
      auto op = op_from_name(fn->op()->str());
      if (!op)
        throw Error(ErrorCategory::Unsupported,
                    fmt::format("'{}': node {} '{}': unknown op '{}'", origin, i, n.name, fn->op()->str()));
      n.op = *op;
      if (fn->inputs()) for (const auto* s : *fn->inputs()) n.inputs.push_back(s->str());
      if (fn->outputs()) for (const auto* s : *fn->outputs()) n.outputs.push_back(s->str());
      n.training_only = fn->training_only();
      if (fn->attrs())
        for (const auto* a : *fn->attrs()) {
          AttrValue val;
          switch (a->kind()) {
            case fb::AttrKind::Int: val = a->i(); break;
            case fb::AttrKind::Float: val = a->f(); break;
            case fb::AttrKind::Ints: val = a->ints() ? std::vector<int64_t>(a->ints()->begin(), a->ints()->end()) : std::vector<int64_t>{}; break;
            case fb::AttrKind::Floats: val = a->floats() ? std::vector<float>(a->floats()->begin(), a->floats()->end()) : std::vector<float>{}; break;
            case fb::AttrKind::String: val = str(a->s()); break;
            default:
              bad(origin, fmt::format("node {} '{}': attribute '{}' has unknown kind {}", i, n.name, a->name()->str(), int(a->kind())));
          }
          if (!n.attrs.emplace(a->name()->str(), std::move(val)).second)
            bad(origin, fmt::format("node {} '{}': attribute '{}' appears twice", i, n.name, a->name()->str()));
        }
      g.nodes.push_back(std::move(n));
    }
  if (f->metadata())
    for (const auto* kv : *f->metadata()) g.metadata[kv->key()->str()] = str(kv->value());
  try {
    verify(g);
  } catch (const Error& e) {
    throw Error(e.category(), fmt::format("'{}': {}", origin, e.message()));
  }
  return g;
}

std::vector<uint8_t> read_file_bytes(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) fail(ErrorCategory::Io, "'{}': no such file", file.string());
  if (std::filesystem::is_directory(file, ec)) fail(ErrorCategory::Io, "'{}': is a directory", file.string());
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) fail(ErrorCategory::Io, "'{}': cannot open", file.string());
  const auto size = in.tellg();
  std::vector<uint8_t> bytes(size_t(std::max<std::streamoff>(0, std::streamoff(size))));
  in.seekg(0);
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size())))
    fail(ErrorCategory::Io, "'{}': read failed", file.string());
  return bytes;
}

void save(const Graph& g, const std::filesystem::path& file) {
  const auto bytes = serialize(g);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(ErrorCategory::Io, "'{}': cannot open for writing", file.string());
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!out) fail(ErrorCategory::Io, "'{}': write failed", file.string());
}

Graph load(const std::filesystem::path& file) {
  const auto bytes = read_file_bytes(file);
  return deserialize(bytes, file.string());
}

}  // namespace vilrt::ir
