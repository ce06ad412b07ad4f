#include "memory_plan.h"

#include <algorithm>
#include <numeric>

namespace vilrt::compiler::detail {

MemoryAssignment plan_memory(const std::vector<Interval>& b, uint64_t alignment, bool reuse) {
  MemoryAssignment m;
  m.offsets.assign(b.size(), 0);
  for (const auto& x : b) m.no_reuse_bytes += x.size;
  if (!reuse) {
    uint64_t off = 0;
    for (size_t i = 0; i < b.size(); ++i) {
      m.offsets[i] = off;
      off += b[i].size;
    }
    m.arena_bytes = off;
    return m;
  }
  std::vector<size_t> order(b.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    if (b[x].size != b[y].size) return b[x].size > b[y].size;
    if (b[x].first != b[y].first) return b[x].first < b[y].first;
    return x < y;
  });
  std::vector<size_t> placed;
  for (size_t i : order) {
    std::vector<std::pair<uint64_t, uint64_t>> busy;  // [offset, end) of lifetime-overlapping placed buffers
    for (size_t j : placed)
      if (!(b[i].last < b[j].first || b[j].last < b[i].first)) busy.emplace_back(m.offsets[j], m.offsets[j] + b[j].size);
    std::sort(busy.begin(), busy.end());
    uint64_t off = 0;
    for (const auto& [s, e] : busy) {
      if (s >= off + b[i].size) break;
      off = std::max(off, (e + alignment - 1) / alignment * alignment);
    }
    m.offsets[i] = off;
    m.arena_bytes = std::max(m.arena_bytes, off + b[i].size);
    placed.push_back(i);
  }
  return m;
}

}  // namespace vilrt::compiler::detail
