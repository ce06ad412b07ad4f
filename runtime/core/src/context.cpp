// ExecutionContext: arena, I/O binding (zero-copy where the layout allows), running the segments.
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "vilrt/error.h"
#include "vilrt/runtime/engine.h"
#include "vilrt/runtime/host_memory.h"

namespace vilrt::rt {

int64_t now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

namespace {

uint32_t root_of(const plan::Plan& p, uint32_t b) {
  while (p.bindings[b].view_of >= 0) b = uint32_t(p.bindings[b].view_of);
  return b;
}

void check_view(const TensorInfo& t, const char* what, const Shape& shape, ElementType type, const void* data) {
  if (type != t.type)
    fail(ErrorCategory::InvalidArgument, "{} '{}': dtype {} given, the plan expects {} (shape {})", what, t.name, to_string(type),
         to_string(t.type), shape_str(t.shape));
  if (shape != t.shape)
    fail(ErrorCategory::InvalidArgument, "{} '{}': shape {} given, the plan expects {}", what, t.name, shape_str(shape), shape_str(t.shape));
  if (!data) fail(ErrorCategory::InvalidArgument, "{} '{}': null data pointer", what, t.name);
}

}  // namespace

ExecutionContext::ExecutionContext(std::shared_ptr<const Engine> e) : engine_(std::move(e)) {
  const plan::Plan& p = engine_->plan_;
  const uint64_t bytes = (std::max<uint64_t>(p.memory.arena_bytes, 64) + 63) / 64 * 64;
  arena_ = static_cast<uint8_t*>(host_alloc(bytes, engine_->opts_.huge_pages));
  if (!arena_) fail(ErrorCategory::Device, "cannot allocate a {}-byte arena", bytes);
  std::memset(arena_, 0, bytes);
  const size_t ni = engine_->inputs_.size(), no = engine_->outputs_.size();
  in_bufs_.resize(ni);
  in_ptrs_.assign(ni, nullptr);
  in_zero_copy_.assign(ni, false);
  out_bufs_.resize(no);
  out_ptrs_.assign(no, nullptr);
  out_zero_copy_.assign(no, false);
  for (size_t i = 0; i < ni; ++i) in_bufs_[i].assign(size_t(numel(engine_->inputs_[i].shape)), 0.f);
  // An input is read in place unless a kernel writes into its storage (in-place kernels).
  std::vector<bool> written(p.bindings.size(), false);
  for (const auto& k : p.kernels)
    for (uint32_t o : k.outputs) written[root_of(p, o)] = true;
  for (size_t i = 0; i < ni; ++i) {
    const uint32_t b = engine_->inputs_[i].binding;
    in_zero_copy_[i] = p.bindings[b].view_of < 0 && !written[b];
  }
  for (size_t i = 0; i < no; ++i) {
    const uint32_t b = engine_->outputs_[i].binding;
    bool is_input = false;
    for (const auto& t : engine_->inputs_) is_input |= root_of(p, t.binding) == root_of(p, b);
    out_zero_copy_[i] = p.bindings[b].view_of < 0 && !is_input;
  }
  binding_ptrs_.assign(p.bindings.size(), nullptr);
  for (const auto& pr : engine_->prepared_) seg_ctx_.push_back(pr->create_context());
  set_profiling(engine_->opts_.profile);
  rebind();
}

ExecutionContext::~ExecutionContext() {
  seg_ctx_.clear();
  std::free(arena_);
}

void ExecutionContext::rebind() {
  const plan::Plan& p = engine_->plan_;
  for (size_t b = 0; b < p.bindings.size(); ++b) binding_ptrs_[b] = arena_ + p.bindings[b].offset;
  auto redirect = [&](uint32_t root, uint8_t* base) {
    for (uint32_t b = 0; b < p.bindings.size(); ++b)
      if (root_of(p, b) == root) binding_ptrs_[b] = base + (p.bindings[b].offset - p.bindings[root].offset);
  };
  for (size_t i = 0; i < in_ptrs_.size(); ++i) {
    const void* src = in_ptrs_[i] ? in_ptrs_[i] : in_bufs_[i].data();
    if (in_zero_copy_[i]) redirect(engine_->inputs_[i].binding, static_cast<uint8_t*>(const_cast<void*>(src)));
  }
  for (size_t i = 0; i < out_ptrs_.size(); ++i)
    if (out_ptrs_[i] && out_zero_copy_[i]) redirect(engine_->outputs_[i].binding, reinterpret_cast<uint8_t*>(out_ptrs_[i]));
  ptrs_dirty_ = false;
}

void ExecutionContext::set_profiling(bool on) {
  profiling_ = on;
  if (on) profile_.kernels.assign(engine_->plan_.kernels.size(), {});
}

void ExecutionContext::set_input(std::string_view name, const ConstTensorView& v) {
  const size_t i = engine_->input_index(name);
  check_view(engine_->inputs_[i], "input", v.shape, v.type, v.data);
  if (in_ptrs_[i] != v.data) { in_ptrs_[i] = v.data; ptrs_dirty_ = true; }
}

void ExecutionContext::copy_input(std::string_view name, const ConstTensorView& v) {
  const size_t i = engine_->input_index(name);
  check_view(engine_->inputs_[i], "input", v.shape, v.type, v.data);
  std::memcpy(in_bufs_[i].data(), v.data, in_bufs_[i].size() * 4);
  if (in_ptrs_[i] != in_bufs_[i].data()) { in_ptrs_[i] = in_bufs_[i].data(); ptrs_dirty_ = true; }
}

std::span<float> ExecutionContext::input_buffer(std::string_view name) {
  const size_t i = engine_->input_index(name);
  if (in_ptrs_[i] != in_bufs_[i].data()) { in_ptrs_[i] = in_bufs_[i].data(); ptrs_dirty_ = true; }
  return in_bufs_[i];
}

void ExecutionContext::set_output(std::string_view name, const TensorView& v) {
  const size_t i = engine_->output_index(name);
  check_view(engine_->outputs_[i], "output", v.shape, v.type, v.data);
  float* d = static_cast<float*>(v.data);
  if (out_ptrs_[i] != d) { out_ptrs_[i] = d; ptrs_dirty_ = true; }
}

std::span<const float> ExecutionContext::output(std::string_view name) const {
  const size_t i = engine_->output_index(name);
  const size_t n = size_t(numel(engine_->outputs_[i].shape));
  if (out_ptrs_[i]) return {out_ptrs_[i], n};
  return {reinterpret_cast<const float*>(binding_ptrs_[engine_->outputs_[i].binding]), n};
}

Tensor ExecutionContext::output_tensor(std::string_view name) const {
  const auto s = output(name);
  return Tensor(engine_->outputs_[engine_->output_index(name)].shape, std::vector<float>(s.begin(), s.end()));
}

void ExecutionContext::run() {
  const plan::Plan& p = engine_->plan_;
  const bool prof = profiling_;
  const int64_t t0 = prof ? now_ns() : 0;
  if (ptrs_dirty_) rebind();
  if (prof) profile_.run_start_ns = t0;
  for (size_t i = 0; i < in_ptrs_.size(); ++i) {
    if (!in_ptrs_[i])
      fail(ErrorCategory::InvalidArgument, "input '{}' ({}) was never set (set_input, copy_input or input_buffer)",
           engine_->inputs_[i].name, shape_str(engine_->inputs_[i].shape));
    if (!in_zero_copy_[i]) {
      const auto& b = p.bindings[engine_->inputs_[i].binding];
      std::memcpy(arena_ + b.offset, in_ptrs_[i], in_bufs_[i].size() * 4);
    }
  }
  const int64_t t1 = prof ? now_ns() : 0;
  RunArgs args;
  args.binding_ptrs = binding_ptrs_;
  args.profile = prof ? &profile_ : nullptr;
  const auto& segs = engine_->segments_;
  for (size_t s = 0; s < seg_ctx_.size(); ++s) {
    args.backend_id = segs[s].backend;
    seg_ctx_[s]->execute(args);
  }
  const int64_t t2 = prof ? now_ns() : 0;
  for (size_t i = 0; i < out_ptrs_.size(); ++i)
    if (out_ptrs_[i] && !out_zero_copy_[i]) {
      const auto& b = p.bindings[engine_->outputs_[i].binding];
      std::memcpy(out_ptrs_[i], binding_ptrs_[engine_->outputs_[i].binding], size_t(numel(b.shape)) * 4);
    }
  if (prof) {
    const int64_t t3 = now_ns();
    profile_.input_copy_ns = t1 - t0;
    profile_.output_copy_ns = t3 - t2;
    profile_.run_total_ns = t3 - t0;
  }
}

}  // namespace vilrt::rt
