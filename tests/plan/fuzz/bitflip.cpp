// plan_bitflip IN OUT SEED [TAIL_BYTES]: copies plan file IN to OUT with one bit flipped (position
// drawn from SEED among the last TAIL_BYTES bytes, default 200000) and the header checksum re-sealed
// (plan::reseal), so the mutant passes the checksum. Used by tests/plan/bitflip_reseal.sh.
#include <cstdio>
#include <cstdlib>
#include <random>

#include "vilrt/plan/plan.h"
#include "vilrt/ir/serialize.h"

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s IN OUT SEED [TAIL_BYTES]\n", argv[0]);
    return 2;
  }
  auto bytes = vilrt::ir::read_file_bytes(argv[1]);
  const size_t tail = argc > 4 ? size_t(std::strtoull(argv[4], nullptr, 10)) : 200000;
  if (bytes.size() <= vilrt::plan::kHeaderBytes) return 2;
  const size_t body = bytes.size() - vilrt::plan::kHeaderBytes, span = std::min(tail, body);
  std::mt19937_64 r(std::strtoull(argv[3], nullptr, 10));
  const size_t at = bytes.size() - span + size_t(r() % span), bit = size_t(r() % 8);
  bytes[at] ^= uint8_t(1u << bit);
  vilrt::plan::reseal(bytes);
  FILE* f = std::fopen(argv[2], "wb");
  if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) return 1;
  std::fclose(f);
  std::printf("%zu %zu\n", at, bit);
  return 0;
}
