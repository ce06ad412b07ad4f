// Plan-loader fuzz entry point and structure-aware mutator (plan_fuzz.h).
#include "plan_fuzz.h"

#include <cstring>
#include <limits>
#include <random>

#include "vilrt/plan/plan.h"
#include "vilrt/error.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::plan_fuzz {
namespace {

using Rng = std::mt19937_64;

int64_t pick_int(Rng& r, int64_t cur) {
  static constexpr int64_t kSpecial[] = {0, 1, -1, 2, 3, 4, 7, 8, 9, 64, 255, 256, 4096, 65536, int64_t(1) << 24,
                                         int64_t(1) << 31, int64_t(1) << 32, int64_t(1) << 56,
                                         std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::min()};
  switch (r() % 4) {
    case 0: return kSpecial[r() % std::size(kSpecial)];
    case 1: return int64_t(uint64_t(cur) + r() % 9 - 4);  // unsigned: wraps instead of overflowing
    case 2: return int64_t(uint64_t(cur) ^ (uint64_t(1) << (r() % 64)));
    default: return int64_t(0 - uint64_t(cur));
  }
}
template <typename T>
void tweak(Rng& r, T& v) {
  v = T(pick_int(r, int64_t(v)));
}
void tweak_float(Rng& r, float& f) {
  static constexpr float kSpecial[] = {0.f, 1.f, -1.f, 0.5f, 2.f, 1e30f, -1e30f, 1e-30f,
                                       std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()};
  f = r() % 2 ? kSpecial[r() % std::size(kSpecial)] : f * float(int64_t(r() % 5) - 2);
}
template <typename V>
size_t any(Rng& r, const V& v) { return v.empty() ? 0 : size_t(r() % v.size()); }

void mutate_attr(Rng& r, ir::AttrValue& v) {
  if (auto* x = std::get_if<int64_t>(&v)) tweak(r, *x);
  if (auto* x = std::get_if<float>(&v)) tweak_float(r, *x);
  if (auto* x = std::get_if<std::vector<int64_t>>(&v)) {
    if (x->empty() || r() % 4 == 0) { if (r() % 2 && !x->empty()) x->pop_back(); else x->push_back(pick_int(r, 1)); }
    else tweak(r, (*x)[any(r, *x)]);
  }
  if (auto* x = std::get_if<std::vector<float>>(&v)) {
    if (x->empty() || r() % 4 == 0) { if (r() % 2 && !x->empty()) x->pop_back(); else x->push_back(1.f); }
    else tweak_float(r, (*x)[any(r, *x)]);
  }
  if (auto* x = std::get_if<std::string>(&v)) *x = r() % 2 ? std::string("nearest") : std::string("bogus");
}

void mutate_kernel(Rng& r, plan::Plan& p, plan::Kernel& k) {
  switch (r() % 12) {
    case 0: k.kind = plan::KernelKind(r() % (size_t(plan::KernelKind::kCount) + 1)); break;
    case 1: if (!k.operands.empty()) { auto& o = k.operands[any(r, k.operands)]; r() % 3 ? tweak(r, o.index) : void(o.type = plan::Operand::Type(r() % 4)); } break;
    case 2: if (!k.operands.empty()) k.operands.pop_back(); else k.operands.push_back({plan::Operand::Type::Binding, 0}); break;
    case 3: if (!k.outputs.empty()) k.outputs[0] = uint32_t(r() % (p.bindings.size() + 1)); break;
    case 4: case 5:
      if (!k.attrs.empty()) {
        auto it = k.attrs.begin();
        std::advance(it, any(r, k.attrs));
        if (r() % 8 == 0) k.attrs.erase(it); else mutate_attr(r, it->second);
      }
      break;
    case 6: {
      int32_t* f[] = {&k.conv.kernel_h, &k.conv.kernel_w, &k.conv.stride_h, &k.conv.stride_w, &k.conv.pad_top, &k.conv.pad_left,
                      &k.conv.pad_bottom, &k.conv.pad_right, &k.conv.dilation_h, &k.conv.dilation_w, &k.conv.groups};
      tweak(r, *f[r() % std::size(f)]);
      break;
    }
    case 7:
      switch (r() % 4) {
        case 0: k.epilogue.activation = plan::Activation(r() % 8); break;
        case 1: tweak_float(r, k.epilogue.alpha); break;
        case 2: k.epilogue.has_bias = !k.epilogue.has_bias; break;
        default: k.epilogue.has_residual = !k.epilogue.has_residual; break;
      }
      break;
    case 8: if (!k.dispatch.empty()) tweak(r, k.dispatch[any(r, k.dispatch)]); break;
    case 9: if (!k.spec_constants.empty()) tweak(r, k.spec_constants[any(r, k.spec_constants)].value); break;
    case 10: k.storage = plan::DType(r() % 3); break;
    default: if (!k.operands.empty()) k.operands.insert(k.operands.begin(), k.operands[any(r, k.operands)]); break;
  }
}

void mutate_binding(Rng& r, plan::Binding& b) {
  switch (r() % 8) {
    case 0: case 1: if (!b.shape.empty()) tweak(r, b.shape[any(r, b.shape)]); break;
    case 2: if (!b.strides.empty()) tweak(r, b.strides[any(r, b.strides)]); break;
    case 3: tweak(r, b.offset); break;
    case 4: tweak(r, b.extent); break;
    case 5: tweak(r, b.view_of); break;
    case 6: tweak(r, b.buffer); break;
    default: r() % 2 ? void(b.layout = plan::Layout(r() % 3)) : void(b.dtype = plan::DType(r() % 3)); break;
  }
}

void mutate(Rng& r, plan::Plan& p) {
  const uint64_t what = r() % 16;
  if (what < 6 && !p.kernels.empty()) return mutate_kernel(r, p, p.kernels[any(r, p.kernels)]);
  if (what < 10 && !p.bindings.empty()) return mutate_binding(r, p.bindings[any(r, p.bindings)]);
  switch (what) {
    case 10:
      if (!p.memory.buffers.empty()) {
        auto& b = p.memory.buffers[any(r, p.memory.buffers)];
        switch (r() % 4) { case 0: tweak(r, b.offset); break; case 1: tweak(r, b.size); break;
                           case 2: tweak(r, b.first_kernel); break; default: tweak(r, b.last_kernel); break; }
      }
      break;
    case 11: r() % 2 ? tweak(r, p.memory.arena_bytes) : tweak(r, p.memory.alignment); break;
    case 12:
      if (!p.weight_refs.empty()) {
        auto& w = p.weight_refs[any(r, p.weight_refs)];
        switch (r() % 3) { case 0: if (!w.shape.empty()) tweak(r, w.shape[any(r, w.shape)]); break;
                           case 1: tweak(r, w.offset); break; default: w.dtype = plan::DType(r() % 2); break; }
      }
      break;
    case 13:  // kernel order: swap, remove, reverse
      if (p.kernels.size() > 1) {
        const uint64_t m = r() % 3;
        if (m == 0) std::swap(p.kernels[any(r, p.kernels)], p.kernels[any(r, p.kernels)]);
        else if (m == 1) p.kernels.erase(p.kernels.begin() + std::ptrdiff_t(any(r, p.kernels)));
        else std::reverse(p.kernels.begin(), p.kernels.end());
      }
      break;
    case 14:
      if (!p.inputs.empty()) {
        auto& t = p.inputs[any(r, p.inputs)];
        if (r() % 2) tweak(r, t.binding); else if (!t.shape.empty()) tweak(r, t.shape[any(r, t.shape)]);
      }
      break;
    default:
      if (!p.outputs.empty()) p.outputs[any(r, p.outputs)].binding = uint32_t(r() % (p.bindings.size() + 1));
      break;
  }
}

}  // namespace

Outcome fuzz_plan_bytes(std::span<const uint8_t> bytes) {
  std::vector<uint8_t> file(bytes.begin(), bytes.end());
  if (file.size() >= plan::kHeaderBytes) {
    const uint64_t payload = file.size() - plan::kHeaderBytes;
    std::memcpy(file.data() + 16, &payload, 8);  // header: payload size, then the checksum
    plan::reseal(file);
  }
  plan::Plan p;
  try {
    p = plan::deserialize(file, "fuzz");
  } catch (const Error&) {
    return Outcome::Rejected;
  }
  try {
    rt::EngineOptions o;
    o.backend = "cpu";
    o.threads = 1;
    o.log_config = false;
    o.max_memory_bytes = uint64_t(256) << 20;
    auto engine = rt::Engine::create(std::move(p), o);
    auto ctx = engine->create_context();
    for (const auto& in : engine->inputs())
      for (float& v : ctx->input_buffer(in.name)) v = 0.25f;
    ctx->run();
  } catch (const Error&) {
    return Outcome::Rejected;
  }
  return Outcome::Ran;
}

std::vector<uint8_t> mutate_plan(std::span<const uint8_t> bytes, uint64_t seed) {
  std::vector<uint8_t> file(bytes.begin(), bytes.end());
  if (file.size() < plan::kHeaderBytes) return {};
  plan::reseal(file);
  plan::Plan p;
  try {
    p = plan::deserialize(file, "fuzz");
  } catch (const Error&) {
    return {};
  }
  Rng r(seed);
  const int n = 1 + int(r() % 3);
  for (int i = 0; i < n; ++i) mutate(r, p);
  return plan::serialize(p);
}

}  // namespace vilrt::plan_fuzz
