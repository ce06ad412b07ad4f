#include "vilrt/tensor.h"

#include <fstream>

#include "vilrt/error.h"

namespace vilrt {

int64_t numel(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s) n *= d;
  return n;
}

std::string shape_str(const Shape& s) {
  if (s.empty()) return "scalar";
  std::string r;
  for (size_t i = 0; i < s.size(); ++i) r += (i ? "x" : "") + std::to_string(s[i]);
  return r;
}

Tensor::Tensor(Shape s, std::vector<float> d) : shape(std::move(s)), data(std::move(d)) {
  if (int64_t(data.size()) != numel(shape))
    fail(ErrorCategory::Internal, "tensor of shape {} given {} values", shape_str(shape), data.size());
}

Tensor load_raw_f32(const std::filesystem::path& file, const Shape& shape) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    fail(ErrorCategory::Io, "'{}': no such file", file.string());
  const auto bytes = std::filesystem::file_size(file, ec);
  const int64_t want = numel(shape) * int64_t(sizeof(float));
  if (ec) fail(ErrorCategory::Io, "'{}': cannot stat: {}", file.string(), ec.message());
  if (int64_t(bytes) != want)
    fail(ErrorCategory::InvalidArgument,
         "'{}': size is {} bytes, expected {} bytes (float32 tensor of shape {})", file.string(),
         bytes, want, shape_str(shape));
  Tensor t(shape);
  std::ifstream in(file, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(t.ptr()), want))
    fail(ErrorCategory::Io, "'{}': read failed", file.string());
  return t;
}

void save_raw_f32(const std::filesystem::path& file, const Tensor& t) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(ErrorCategory::Io, "'{}': cannot open for writing", file.string());
  out.write(reinterpret_cast<const char*>(t.ptr()), std::streamsize(t.data.size() * sizeof(float)));
  out.close();  // a full disk shows at the final flush
  if (!out) fail(ErrorCategory::Io, "'{}': write failed ({} bytes; disk full?)", file.string(), t.data.size() * sizeof(float));
}

void fill_uniform(Tensor& t, uint64_t seed, float lo, float hi) {
  uint64_t s = seed;
  for (float& v : t.data) {
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const double u = double(z >> 11) * (1.0 / 9007199254740992.0);
    v = float(lo + (hi - lo) * u);
  }
}

}  // namespace vilrt
