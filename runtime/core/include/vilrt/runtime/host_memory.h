// vilrt/runtime/host_memory.h — the host allocations of contexts (arena, backend scratch).
//
// Ownership: host_alloc returns memory the caller frees with std::free (HostBlock does it).
// Thread-safety: no shared state. Failure: nullptr (HostBlock: empty); the caller reports it.
//
// Blocks of at least kHugePageBytes are 2 MiB aligned and, if asked, advised as transparent huge
// pages (Linux madvise(MADV_HUGEPAGE); THP set to "madvise" honours only advised memory). The advice
// may be ignored (THP "never", no free huge pages, other OS): the block is then ordinary memory.
// Why: a high-resolution conv reads 16-32 channel planes at once, a different 4 KiB page for each
// row of each; on huge pages its loads stop waiting on page walks (bench_cpu_kernels, 1 thread, the
// input on huge pages against malloc: c3_32to16_192x624 8.57 -> 7.83 ms, pw_16to64_192x624 4.16 ->
// 3.87, dw3_16_192x624 1.00 -> 0.90).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <memory>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace vilrt::rt {

inline constexpr size_t kHugePageBytes = size_t(2) << 20;

// bytes rounded up to the alignment (64 bytes, or 2 MiB for huge blocks); nullptr if it fails.
inline void* host_alloc(size_t bytes, bool huge_pages) {
  const bool huge = huge_pages && bytes >= kHugePageBytes;
  const size_t align = huge ? kHugePageBytes : 64;
  const size_t n = (std::max<size_t>(bytes, 1) + align - 1) / align * align;
  void* p = std::aligned_alloc(align, n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (p && huge) (void)madvise(p, n, MADV_HUGEPAGE);  // advice only: failure leaves ordinary pages
#endif
  return p;
}

struct HostFree {
  void operator()(void* p) const noexcept { std::free(p); }
};
using HostBlock = std::unique_ptr<void, HostFree>;

}  // namespace vilrt::rt
