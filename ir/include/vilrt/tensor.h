// vilrt/tensor.h — a dense host tensor of float32, row-major (NCHW for images).
//
// Ownership: a Tensor owns its data (value semantics; copies deep-copy). Not thread-safe for
// concurrent mutation; concurrent reads are fine. Raw-file helpers throw vilrt::Error (Io /
// InvalidArgument) naming the file and the expected vs actual size.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vilrt {

using Shape = std::vector<int64_t>;

int64_t numel(const Shape& s);
std::string shape_str(const Shape& s);  // "1x3x96x320"

struct Tensor {
  Shape shape;
  std::vector<float> data;

  Tensor() = default;
  explicit Tensor(Shape s, float fill = 0.f) : shape(std::move(s)), data(size_t(numel(shape)), fill) {}
  Tensor(Shape s, std::vector<float> d);

  int64_t size() const { return int64_t(data.size()); }
  int64_t rank() const { return int64_t(shape.size()); }
  int64_t dim(int64_t i) const { return shape.at(size_t(i < 0 ? i + rank() : i)); }
  float* ptr() { return data.data(); }
  const float* ptr() const { return data.data(); }
};

// Raw little-endian float32 files, as trtexec's --loadInputs takes them.
Tensor load_raw_f32(const std::filesystem::path& file, const Shape& shape);
void save_raw_f32(const std::filesystem::path& file, const Tensor& t);

// Deterministic pseudo-random fill in [lo, hi) (splitmix64), for seeded inputs and weights.
void fill_uniform(Tensor& t, uint64_t seed, float lo, float hi);

}  // namespace vilrt
