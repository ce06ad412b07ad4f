// Internal: liveness-based placement of buffers in one arena.
#pragma once

#include <cstdint>
#include <vector>

namespace vilrt::compiler::detail {

struct Interval {
  uint64_t size;  // bytes, already a multiple of the alignment
  int first;      // first kernel that touches it (-1: before the first kernel)
  int last;       // last kernel that touches it (inclusive)
};

struct MemoryAssignment {
  std::vector<uint64_t> offsets;  // per interval
  uint64_t arena_bytes = 0;
  uint64_t no_reuse_bytes = 0;
};

// Greedy by size: largest buffers first, each at the lowest aligned offset that overlaps no placed
// buffer whose lifetime intersects its own. Deterministic (ties by first use, then index).
// reuse = false gives every buffer its own range (the no-reuse layout).
MemoryAssignment plan_memory(const std::vector<Interval>& buffers, uint64_t alignment, bool reuse);

}  // namespace vilrt::compiler::detail
