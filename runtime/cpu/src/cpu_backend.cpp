// The CPU Backend: segments of Ops, contexts with a thread pool and scratch, profiling hooks.
#include "vilrt/cpu/cpu_backend.h"

#include <fmt/format.h>

#include <cstdlib>

#include "ops.h"
#include "vilrt/cpu/isa.h"
#include "vilrt/error.h"
#include "vilrt/runtime/host_memory.h"
#include "vilrt/runtime/registry.h"

namespace vilrt::cpu {
namespace {

class CpuSegment;

class CpuSegmentContext final : public rt::SegmentContext {
 public:
  CpuSegmentContext(const CpuSegment& s, int threads, int64_t scratch_floats, bool huge_pages);
  ~CpuSegmentContext() override {
    for (float* p : scratch_) std::free(p);
  }
  void execute(const rt::RunArgs& args) override;

 private:
  const CpuSegment& seg_;
  ThreadPool pool_;
  std::vector<float*> scratch_;
  int64_t scratch_floats_;
};

class CpuSegment final : public rt::PreparedSegment {
 public:
  CpuSegment(const plan::Plan& p, uint32_t first, uint32_t last, const rt::BackendOptions& o) : first_(first), last_(last) {
    isa_ = select_isa(o.cpu.isa);
    table_ = &kernel_table(isa_);
    // BF16 dot products: a bf16 plan asks for them (or the engine option, for fp16 plans); only where
    // the CPU has avx512_bf16 (elsewhere the plan runs as FP16 storage, FP32 arithmetic).
    bf16_ = (o.cpu.bf16 || p.bf16) && isa_ == rt::CpuIsa::Avx512 && cpu_features().avx512bf16;
    threads_ = o.threads > 0 ? o.threads : cpu_features().cores;
    huge_pages_ = o.huge_pages;
    const plan::Plan* src = &p;
    if (first == 0 && last == p.kernels.size()) {  // the whole plan: NC4HW4 may run as plain
      int n = 0;
      if (auto q = relayout_plain(p, &n)) {
        relaid_ = std::make_unique<plan::Plan>(std::move(*q));
        src = relaid_.get();
        relaid_count_ = n;
      }
    }
    for (uint32_t k = first; k < last; ++k) ops_.push_back(make_op(*src, k, *table_, threads_, bf16_, o.cpu.winograd));
    for (uint32_t k = first; k < last; ++k)
      if (o.strict && ops_[k - first]->generic())
        fail(ErrorCategory::Unsupported,
             "kernel {} '{}' ({}): the CPU backend runs it only through its reference fallback, which FallbackPolicy::Strict refuses",
             k, src->kernels[k].name, plan::kernel_kind_name(src->kernels[k].kind));
    if (o.cpu.fuse) fused_ = fuse_ops(*src, first, ops_, *table_);
    if (relaid_) {
      relaid_->weights.clear();
      relaid_->weights.shrink_to_fit();
    }
    for (const auto& op : ops_) {
      scratch_ = std::max(scratch_, op->scratch_floats(threads_));
      weights_ += op->weight_bytes();
      generic_ += op->generic() ? 1 : 0;
    }
  }
  std::unique_ptr<rt::SegmentContext> create_context() const override {
    return std::make_unique<CpuSegmentContext>(*this, threads_, scratch_, huge_pages_);
  }
  uint64_t weight_bytes() const override { return weights_; }
  uint64_t context_scratch_bytes() const override { return uint64_t(scratch_) * 4 * uint64_t(threads_); }
  std::string describe() const override {
    return fmt::format("cpu: {}{} ({}), {} thread(s), kernels {}..{} ({} on the reference fallback, {} pointwise->depthwise fused "
                       "({} with their project pointwise), {} conv->depthwise fused ({} with their project pointwise), {} squeeze-excite->pointwise "
                       "fused ({} pooled by their depthwise), {} attention K/V projections folded, {} NC4HW4 bindings run as plain)",
                       rt::to_string(isa_), bf16_ ? "+bf16" : "", cpu_features().model, threads_, first_, last_, generic_, fused_.pw_dw,
                       fused_.pw_dw_pw, fused_.conv_dw, fused_.conv_dw_pw, fused_.se_pw, fused_.dw_se_pw, fused_.gqa_kv, relaid_count_);
  }

  uint32_t first_, last_;
  rt::CpuIsa isa_ = rt::CpuIsa::Scalar;
  const KernelTable* table_ = nullptr;
  int threads_ = 1;
  bool huge_pages_ = true;
  std::vector<std::unique_ptr<Op>> ops_;
  int64_t scratch_ = 0;
  uint64_t weights_ = 0;
  int generic_ = 0;
  bool bf16_ = false;
  FuseCounts fused_;
  std::unique_ptr<plan::Plan> relaid_;  // the plan with NC4HW4 bindings as plain (ops may point into it)
  int relaid_count_ = 0;
};

CpuSegmentContext::CpuSegmentContext(const CpuSegment& s, int threads, int64_t scratch_floats, bool huge_pages)
    : seg_(s), pool_(threads), scratch_floats_(scratch_floats) {
  for (int t = 0; t < threads; ++t) {
    const size_t bytes = size_t(std::max<int64_t>(scratch_floats, 16)) * 4;
    float* p = static_cast<float*>(rt::host_alloc(bytes, huge_pages));
    if (!p) fail(ErrorCategory::Device, "cannot allocate {} bytes of CPU scratch", bytes);
    scratch_.push_back(p);
  }
}

void CpuSegmentContext::execute(const rt::RunArgs& args) {
  RunEnv env{args.binding_ptrs, Exec{&pool_, scratch_.data(), scratch_floats_}};
  if (!args.profile) {
    for (const auto& op : seg_.ops_) op->run(env);
    return;
  }
  const int64_t base = args.profile->run_start_ns;
  for (size_t i = 0; i < seg_.ops_.size(); ++i) {
    const int64_t t0 = rt::now_ns();
    seg_.ops_[i]->run(env);
    const int64_t t1 = rt::now_ns();
    auto& r = args.profile->kernels[seg_.first_ + i];
    r.start_ns = t0 - base;
    r.end_ns = t1 - base;
    r.backend = args.backend_id;
  }
}

class CpuBackend final : public rt::Backend {
 public:
  const char* name() const override { return "cpu"; }
  rt::Availability availability(const rt::BackendOptions& o) const override {
    rt::Availability a;
    if (!isa_supported(o.cpu.isa)) {
      a.reason = fmt::format("CPU ISA level '{}' is not supported by this CPU (best: {})", rt::to_string(o.cpu.isa), rt::to_string(best_isa()));
      return a;
    }
    a.available = true;
    a.device = fmt::format("{} ({} hardware threads, {})", cpu_features().model, cpu_features().cores,
                           rt::to_string(o.cpu.isa == rt::CpuIsa::Auto ? best_isa() : o.cpu.isa));
    return a;
  }
  bool supports(const plan::Plan&, uint32_t, const rt::BackendOptions&, std::string*) const override { return true; }
  std::unique_ptr<rt::PreparedSegment> prepare(const plan::Plan& p, uint32_t first, uint32_t last, const rt::SegmentIo&,
                                               const rt::BackendOptions& o) const override {
    return std::make_unique<CpuSegment>(p, first, last, o);
  }
};

}  // namespace

std::unique_ptr<rt::Backend> make_backend() { return std::make_unique<CpuBackend>(); }

std::vector<KernelImpl> kernel_impls(const rt::PreparedSegment& seg) {
  const auto* s = dynamic_cast<const CpuSegment*>(&seg);
  if (!s) fail(ErrorCategory::InvalidArgument, "kernel_impls: the segment '{}' is not a CPU segment", seg.describe());
  std::vector<KernelImpl> v;
  for (size_t i = 0; i < s->ops_.size(); ++i) v.push_back({s->first_ + uint32_t(i), s->ops_[i]->impl(), s->ops_[i]->fallback_reason()});
  return v;
}

}  // namespace vilrt::cpu

namespace vilrt::rt {
std::unique_ptr<Backend> make_cpu_backend() { return cpu::make_backend(); }
}  // namespace vilrt::rt
