// Internal helpers shared by the graph passes: a producer/consumer index and small rewrites.
#pragma once

#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "vilrt/compiler/passes.h"
#include "vilrt/ir/graph.h"

namespace vilrt::compiler::detail {

// Snapshot of who produces and who reads each tensor; rebuild after rewrites.
struct Index {
  explicit Index(const ir::Graph& g);
  const ir::Graph& g;
  std::unordered_map<std::string, size_t> producer;
  std::unordered_map<std::string, std::vector<size_t>> consumers;  // one entry per input slot
  std::set<std::string> outputs;                                   // graph + training outputs

  // Producer node of t when its op is `op` (and it is alive), else nullptr.
  const ir::Node* prod(const std::string& t) const;
  const ir::Node* prod(const std::string& t, ir::OpType op) const;
  int64_t prod_index(const std::string& t) const;
  size_t uses(const std::string& t) const;
  // Read by exactly one input slot and not a graph output.
  bool single_use(const std::string& t) const { return uses(t) == 1 && !outputs.count(t); }
};

// Scalar (single-element) weight value.
bool scalar_weight(const ir::Graph& g, const std::string& t, float* v);
// A weight name not yet in the graph, derived from base.
std::string fresh_weight(const ir::Graph& g, const std::string& base);
// A node name not used by another node.
std::string fresh_node_name(const ir::Graph& g, const std::string& base);
// Longest common '.'-separated prefix of node names (for naming fused nodes), else the last name.
std::string common_prefix(const std::vector<std::string>& names);
// Replace every read of `from` by `to` (graph outputs are not renamed).
void rename_uses(ir::Graph& g, const std::string& from, const std::string& to);
// Drops nodes flagged dead, then re-sorts and re-infers shapes.
void compact(ir::Graph& g, const std::vector<bool>& dead);
// Removes nodes none of whose outputs is read or is a graph/training output (repeatedly), then
// re-sorts and re-infers shapes. Returns the number of nodes removed.
size_t sweep(ir::Graph& g);
// Runs round(g) until it reports no rewrite (each round sees a fresh graph: sweep() after each).
template <typename F>
int fixpoint(ir::Graph& g, F round) {
  int total = 0;
  for (int it = 0; it < 64; ++it) {
    const int n = round(g);
    sweep(g);
    if (n == 0) break;
    total += n;
  }
  return total;
}
// Skips single-use Reshape/Flatten producers: the tensor a chain of reshapes started from.
std::string through_reshapes(const Index& ix, const std::string& t, std::vector<size_t>* chain = nullptr);

}  // namespace vilrt::compiler::detail
