// Plan <-> file bytes: 32-byte header + flatbuffers payload, checked on the way in.
#include <cstring>
#include <fstream>

#include <xxhash.h>

#include "plan_generated.h"
#include "vilrt/plan/plan.h"
#include "vilrt/error.h"

namespace vilrt::plan {
namespace {

namespace fbp = vilrt::plan::fb;
using flatbuffers::FlatBufferBuilder;
using flatbuffers::Offset;

constexpr size_t kChecksumAt = 24;

void put_u32(uint8_t* p, uint32_t v) { std::memcpy(p, &v, 4); }
void put_u64(uint8_t* p, uint64_t v) { std::memcpy(p, &v, 8); }
uint32_t get_u32(const uint8_t* p) { uint32_t v; std::memcpy(&v, p, 4); return v; }
uint64_t get_u64(const uint8_t* p) { uint64_t v; std::memcpy(&v, p, 8); return v; }

// xxh64 of the whole file with the checksum field read as zero.
uint64_t file_checksum(std::span<const uint8_t> b) {
  XXH64_state_t* st = XXH64_createState();
  XXH64_reset(st, 0);
  XXH64_update(st, b.data(), kChecksumAt);
  const uint8_t zero[8] = {};
  XXH64_update(st, zero, 8);
  XXH64_update(st, b.data() + kHeaderBytes, b.size() - kHeaderBytes);
  const uint64_t h = XXH64_digest(st);
  XXH64_freeState(st);
  return h;
}

Offset<flatbuffers::Vector<Offset<flatbuffers::String>>> strings(FlatBufferBuilder& b, const std::vector<std::string>& v) {
  std::vector<Offset<flatbuffers::String>> r;
  for (const auto& s : v) r.push_back(b.CreateString(s));
  return b.CreateVector(r);
}

Offset<fbp::Attr> write_attr(FlatBufferBuilder& b, const std::string& k, const ir::AttrValue& v) {
  auto name = b.CreateString(k);
  Offset<flatbuffers::Vector<int64_t>> ints;
  Offset<flatbuffers::Vector<float>> floats;
  Offset<flatbuffers::String> s;
  if (auto* p = std::get_if<std::vector<int64_t>>(&v)) ints = b.CreateVector(*p);
  if (auto* p = std::get_if<std::vector<float>>(&v)) floats = b.CreateVector(*p);
  if (auto* p = std::get_if<std::string>(&v)) s = b.CreateString(*p);
  fbp::AttrBuilder ab(b);
  ab.add_name(name);
  ab.add_kind(static_cast<fbp::AttrKind>(v.index()));
  if (auto* p = std::get_if<int64_t>(&v)) ab.add_i(*p);
  if (auto* p = std::get_if<float>(&v)) ab.add_f(*p);
  if (!ints.IsNull()) ab.add_ints(ints);
  if (!floats.IsNull()) ab.add_floats(floats);
  if (!s.IsNull()) ab.add_s(s);
  return ab.Finish();
}

// Sub-objects are created one statement at a time: the order in which function arguments are
// evaluated is unspecified (GCC goes right to left on x86-64, left to right on aarch64), and the
// creation order is the byte layout. The order below is the one x86-64 plans have always had.
Offset<fbp::IoTensor> write_io(FlatBufferBuilder& b, const IoTensor& t) {
  const auto description = b.CreateString(t.description);
  const auto std_ = b.CreateVector(t.std);
  const auto mean = b.CreateVector(t.mean);
  const auto shape = b.CreateVector(t.shape);
  const auto name = b.CreateString(t.name);
  return fbp::CreateIoTensor(b, name, t.binding, shape, fbp::DType(t.dtype), fbp::Layout(t.layout), mean, std_, description);
}

Offset<fbp::Kernel> write_kernel(FlatBufferBuilder& b, const Kernel& k) {
  std::vector<fbp::Operand> ops;
  for (const auto& o : k.operands) ops.emplace_back(fbp::OperandType(o.type), o.index);
  std::vector<Offset<fbp::Attr>> attrs;
  for (const auto& [name, v] : k.attrs) attrs.push_back(write_attr(b, name, v));
  std::vector<fbp::SpecConstant> spec;
  for (const auto& s : k.spec_constants) spec.emplace_back(s.id, s.value);
  Offset<fbp::ConvParams> conv;
  Offset<fbp::Epilogue> epi;
  if (k.has_conv) {
    const auto& c = k.conv;
    conv = fbp::CreateConvParams(b, c.kernel_h, c.kernel_w, c.stride_h, c.stride_w, c.pad_top, c.pad_left, c.pad_bottom,
                                 c.pad_right, c.dilation_h, c.dilation_w, c.groups);
    const auto& e = k.epilogue;
    epi = fbp::CreateEpilogue(b, uint8_t(e.activation), e.alpha, e.beta, e.has_bias, e.has_residual, e.has_blend);
  }
  const auto spec_v = b.CreateVectorOfStructs(spec);
  const auto workgroup = b.CreateVector(k.workgroup);
  const auto dispatch = b.CreateVector(k.dispatch);
  const auto fp32_reason = b.CreateString(k.fp32_reason);
  const auto attrs_v = b.CreateVector(attrs);
  const auto outputs = b.CreateVector(k.outputs);
  const auto ops_v = b.CreateVectorOfStructs(ops);
  const auto fused_from = strings(b, k.fused_from);
  const auto name = b.CreateString(k.name);
  return fbp::CreateKernel(b, uint16_t(k.kind), name, fused_from, ops_v, outputs, attrs_v, conv, epi, fbp::DType(k.storage),
                           fbp::DType(k.accumulate), fp32_reason, dispatch, workgroup, spec_v, k.macs, k.bf16);
}

[[noreturn]] void bad(const std::string& origin, const std::string& msg) {
  throw Error(ErrorCategory::InvalidModel, fmt::format("plan '{}': {}", origin, msg));
}

// Copied bytewise: the flatbuffers verifier checks a vector's length field, not that its 8-byte
// elements are 8-byte aligned, and a misaligned typed load is undefined behaviour (fuzzer finding).
template <typename T>
std::vector<T> vec(const flatbuffers::Vector<T>* v) {
  static_assert(std::is_arithmetic_v<T> && FLATBUFFERS_LITTLEENDIAN);
  std::vector<T> r(v ? v->size() : 0);
  if (!r.empty()) std::memcpy(r.data(), v->Data(), r.size() * sizeof(T));
  return r;
}
std::string str(const flatbuffers::String* s) { return s ? s->str() : std::string(); }

IoTensor read_io(const fbp::IoTensor* t) {
  IoTensor r;
  r.name = str(t->name());
  r.binding = t->binding();
  r.shape = vec(t->shape());
  r.dtype = DType(t->dtype());
  r.layout = Layout(t->layout());
  r.mean = vec(t->mean());
  r.std = vec(t->std());
  r.description = str(t->description());
  return r;
}

Kernel read_kernel(const fbp::Kernel* k) {
  Kernel r;
  r.kind = KernelKind(k->kind());
  r.name = str(k->name());
  if (k->fused_from())
    for (const auto* s : *k->fused_from()) r.fused_from.push_back(str(s));
  if (k->operands())
    for (const auto* o : *k->operands()) r.operands.push_back({Operand::Type(uint8_t(o->type())), o->index()});
  r.outputs = vec(k->outputs());
  if (k->attrs())
    for (const auto* a : *k->attrs()) {
      const std::string name = str(a->name());
      switch (a->kind()) {
        case fbp::AttrKind::Int: r.attrs[name] = int64_t(a->i()); break;
        case fbp::AttrKind::Float: r.attrs[name] = a->f(); break;
        case fbp::AttrKind::Ints: r.attrs[name] = vec(a->ints()); break;
        case fbp::AttrKind::Floats: r.attrs[name] = vec(a->floats()); break;
        case fbp::AttrKind::String: r.attrs[name] = str(a->s()); break;
        default: throw Error(ErrorCategory::InvalidModel, fmt::format("kernel '{}': attribute '{}' has an unknown kind", r.name, name));
      }
    }
  if (const auto* c = k->conv()) {
    r.has_conv = true;
    r.conv = {c->kernel_h(), c->kernel_w(), c->stride_h(), c->stride_w(), c->pad_top(), c->pad_left(),
              c->pad_bottom(), c->pad_right(), c->dilation_h(), c->dilation_w(), c->groups()};
  }
  if (const auto* e = k->epilogue()) {
    if (!ir::is_valid_activation(uint8_t(e->activation())))
      throw Error(ErrorCategory::InvalidModel, fmt::format("kernel '{}': unknown activation #{}", r.name, unsigned(e->activation())));
    r.epilogue = {Activation(e->activation()), e->alpha(), e->beta(), e->has_bias(), e->has_residual(), e->has_blend()};
  }
  r.storage = DType(k->storage());
  r.accumulate = DType(k->accumulate());
  r.fp32_reason = str(k->fp32_reason());
  r.dispatch = vec(k->dispatch());
  r.workgroup = vec(k->workgroup());
  if (k->spec_constants())
    for (const auto* s : *k->spec_constants()) r.spec_constants.push_back({s->id(), s->value()});
  r.macs = k->macs();
  r.bf16 = k->bf16();
  return r;
}

// The flatbuffers payload of a plan. with_weights = false leaves the weight blob out (content_hash()
// streams it from the Plan itself, so it is never copied).
void build_payload(FlatBufferBuilder& b, const Plan& p, bool with_weights) {
  std::vector<Offset<fbp::IoTensor>> ins, outs;
  for (const auto& t : p.inputs) ins.push_back(write_io(b, t));
  for (const auto& t : p.outputs) outs.push_back(write_io(b, t));
  std::vector<Offset<fbp::Binding>> binds;
  for (const auto& x : p.bindings) {
    const auto strides = b.CreateVector(x.strides);
    const auto shape = b.CreateVector(x.shape);
    const auto name = b.CreateString(x.name);
    binds.push_back(fbp::CreateBinding(b, name, fbp::DType(x.dtype), fbp::Layout(x.layout), shape, strides, x.offset, x.extent,
                                       x.buffer, x.view_of));
  }
  std::vector<Offset<fbp::Kernel>> kernels;
  for (const auto& k : p.kernels) kernels.push_back(write_kernel(b, k));
  std::vector<Offset<fbp::Buffer>> bufs;
  for (const auto& x : p.memory.buffers) bufs.push_back(fbp::CreateBuffer(b, x.offset, x.size, x.first_kernel, x.last_kernel));
  auto mem = fbp::CreateMemoryPlan(b, p.memory.arena_bytes, p.memory.alignment, p.memory.no_reuse_bytes, b.CreateVector(bufs));
  std::vector<Offset<fbp::WeightRef>> wrefs;
  for (const auto& w : p.weight_refs) {
    const auto shape = b.CreateVector(w.shape);
    const auto name = b.CreateString(w.name);
    wrefs.push_back(fbp::CreateWeightRef(b, name, fbp::DType(w.dtype), shape, w.offset, w.size));
  }
  Offset<flatbuffers::Vector<uint8_t>> blob;
  if (with_weights) {
    b.ForceVectorAlignment(p.weights.size(), sizeof(uint8_t), kWeightAlignment);
    blob = b.CreateVector(p.weights);
  }
  std::vector<Offset<fbp::KeyValue>> meta;
  for (const auto& [k, v] : p.metadata) {
    const auto value = b.CreateString(v);
    const auto key = b.CreateString(k);
    meta.push_back(fbp::CreateKeyValue(b, key, value));
  }
  auto feat = fbp::CreateDeviceFeatures(b, p.features.fp16_storage, p.features.fp16_arithmetic, p.features.subgroup_size);
  const auto meta_v = b.CreateVector(meta);
  const auto wrefs_v = b.CreateVector(wrefs);
  const auto kernels_v = b.CreateVector(kernels);
  const auto binds_v = b.CreateVector(binds);
  const auto outs_v = b.CreateVector(outs);
  const auto ins_v = b.CreateVector(ins);
  const auto model_name = b.CreateString(p.model_name);
  const auto compiler_version = b.CreateString(p.compiler_version);
  auto root = fbp::CreatePlan(b, p.format_version, compiler_version, model_name, p.model_hash, fbp::Backend(p.backend), feat,
                              p.fp16, ins_v, outs_v, binds_v, kernels_v, mem, wrefs_v, blob, meta_v, p.bf16);
  fbp::FinishPlanBuffer(b, root);
}

}  // namespace

std::vector<uint8_t> serialize(const Plan& p) {
  FlatBufferBuilder b(1 << 20);
  build_payload(b, p, true);
  std::vector<uint8_t> out(kHeaderBytes + b.GetSize(), 0);
  std::memcpy(out.data(), kMagic, 8);
  put_u32(out.data() + 8, p.format_version);
  put_u32(out.data() + 12, uint32_t(kHeaderBytes));
  put_u64(out.data() + 16, uint64_t(b.GetSize()));
  std::memcpy(out.data() + kHeaderBytes, b.GetBufferPointer(), b.GetSize());
  reseal(out);
  return out;
}

uint64_t content_hash(const Plan& p) {
  FlatBufferBuilder b(1 << 16);
  build_payload(b, p, false);
  XXH3_state_t* st = XXH3_createState();
  if (!st) fail(ErrorCategory::Internal, "content_hash: XXH3_createState failed");
  XXH3_64bits_reset(st);
  XXH3_64bits_update(st, b.GetBufferPointer(), b.GetSize());
  const uint64_t n = p.weights.size();
  XXH3_64bits_update(st, &n, sizeof n);
  XXH3_64bits_update(st, p.weights.data(), p.weights.size());
  const uint64_t h = XXH3_64bits_digest(st);
  XXH3_freeState(st);
  return h;
}

void reseal(std::vector<uint8_t>& bytes) {
  if (bytes.size() < kHeaderBytes) fail(ErrorCategory::InvalidArgument, "reseal: {} bytes is shorter than the header", bytes.size());
  put_u64(bytes.data() + kChecksumAt, file_checksum(bytes));
}

Plan deserialize(std::span<const uint8_t> bytes, const std::string& origin) {
  // 1. size and header
  if (bytes.empty()) bad(origin, "truncated: the plan file is empty (0 bytes) (size check)");
  if (bytes.size() < kHeaderBytes)
    bad(origin, fmt::format("truncated: {} bytes, the header alone is {} (size check)", bytes.size(), kHeaderBytes));
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) bad(origin, "not a vilrt plan: magic 'VILRTPLN' missing (header check)");
  const uint32_t version = get_u32(bytes.data() + 8);
  if (version > kFormatVersion)
    bad(origin, fmt::format("format version {} is newer than this build supports ({}); recompile the model (version check)",
                            version, kFormatVersion));
  if (version < 1) bad(origin, fmt::format("format version {} is not supported (version check)", version));
  if (get_u32(bytes.data() + 12) != kHeaderBytes)
    bad(origin, fmt::format("header size {} is not {} (header check)", get_u32(bytes.data() + 12), kHeaderBytes));
  const uint64_t payload = get_u64(bytes.data() + 16);
  if (bytes.size() - kHeaderBytes < payload)
    bad(origin, fmt::format("truncated: header says {} payload bytes, the file holds {} (size check)", payload,
                            bytes.size() - kHeaderBytes));
  if (bytes.size() - kHeaderBytes > payload)
    bad(origin, fmt::format("{} unexpected bytes after the payload (size check)", bytes.size() - kHeaderBytes - payload));
  // 2. checksum over the whole file
  const uint64_t want = get_u64(bytes.data() + kChecksumAt), got = file_checksum(bytes);
  if (want != got)
    bad(origin, fmt::format("checksum mismatch: header says {:016x}, contents hash to {:016x}; the file is corrupted (checksum check)",
                            want, got));
  // 3. flatbuffers verifier (on an aligned copy of the payload)
  std::vector<uint8_t> buf(bytes.begin() + kHeaderBytes, bytes.end());
  if (buf.size() >= FLATBUFFERS_MAX_BUFFER_SIZE) bad(origin, "payload is larger than flatbuffers allows (verifier check)");
  flatbuffers::Verifier::Options vopt;
  vopt.max_tables = 1u << 24;
  flatbuffers::Verifier v(buf.data(), buf.size(), vopt);
  if (!fbp::VerifyPlanBuffer(v)) bad(origin, "payload fails the flatbuffers verifier (verifier check)");
  const fbp::Plan* fp = fbp::GetPlan(buf.data());
  // 4. convert, then semantic checks
  Plan p;
  p.format_version = fp->format_version();
  if (p.format_version != version)
    bad(origin, fmt::format("payload format version {} differs from the header's {} (semantic check)", p.format_version, version));
  p.compiler_version = str(fp->compiler_version());
  p.model_name = str(fp->model_name());
  p.model_hash = fp->model_hash();
  if (uint8_t(fp->backend()) > uint8_t(Backend::Vulkan)) bad(origin, "unknown backend (semantic check)");
  p.backend = Backend(fp->backend());
  if (const auto* f = fp->features()) p.features = {f->fp16_storage(), f->fp16_arithmetic(), f->subgroup_size()};
  p.fp16 = fp->fp16();
  p.bf16 = fp->bf16();
  if (fp->inputs()) for (const auto* t : *fp->inputs()) p.inputs.push_back(read_io(t));
  if (fp->outputs()) for (const auto* t : *fp->outputs()) p.outputs.push_back(read_io(t));
  if (fp->bindings())
    for (const auto* x : *fp->bindings()) {
      Binding bd;
      bd.name = str(x->name());
      if (uint8_t(x->dtype()) > 1 || uint8_t(x->layout()) > 1) bad(origin, fmt::format("binding '{}': unknown dtype or layout (semantic check)", bd.name));
      bd.dtype = DType(x->dtype());
      bd.layout = Layout(x->layout());
      bd.shape = vec(x->shape());
      bd.strides = vec(x->strides());
      bd.offset = x->offset();
      bd.extent = x->extent();
      bd.buffer = x->buffer();
      bd.view_of = x->view_of();
      p.bindings.push_back(std::move(bd));
    }
  try {
    if (fp->kernels())
      for (const auto* k : *fp->kernels()) p.kernels.push_back(read_kernel(k));
  } catch (const Error& e) {
    bad(origin, e.message() + " (semantic check)");
  }
  if (const auto* m = fp->memory()) {
    p.memory.arena_bytes = m->arena_bytes();
    p.memory.alignment = m->alignment();
    p.memory.no_reuse_bytes = m->no_reuse_bytes();
    if (m->buffers())
      for (const auto* x : *m->buffers()) p.memory.buffers.push_back({x->offset(), x->size(), x->first_kernel(), x->last_kernel()});
  }
  if (fp->weight_refs())
    for (const auto* w : *fp->weight_refs()) {
      if (uint8_t(w->dtype()) > 1) bad(origin, fmt::format("weight '{}': unknown dtype (semantic check)", str(w->name())));
      p.weight_refs.push_back({str(w->name()), DType(w->dtype()), vec(w->shape()), w->offset(), w->size()});
    }
  p.weights = vec(fp->weights());
  if (fp->metadata())
    for (const auto* kv : *fp->metadata()) p.metadata[str(kv->key())] = str(kv->value());
  try {
    verify(p);
  } catch (const Error& e) {
    bad(origin, e.message());
  }
  return p;
}

void save_plan(const Plan& p, const std::filesystem::path& file) {
  const auto bytes = serialize(p);
  std::ofstream f(file, std::ios::binary | std::ios::trunc);
  if (!f) fail(ErrorCategory::Io, "cannot open '{}' for writing", file.string());
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!f) fail(ErrorCategory::Io, "failed writing {} bytes to '{}'", bytes.size(), file.string());
}

Plan load_plan(const std::filesystem::path& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) fail(ErrorCategory::Io, "cannot open plan '{}'", file.string());
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) fail(ErrorCategory::Io, "failed reading plan '{}'", file.string());
  return deserialize(bytes, file.string());
}

}  // namespace vilrt::plan
