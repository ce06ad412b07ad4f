// Import-time constants: initializers, Constant nodes and folded shape computations.
// Internal to vilrt_onnx. Value types; no shared state.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vilrt/tensor.h"

namespace vilrt::onnx::detail {

// ONNX TensorProto.DataType values used here (onnx.proto numbering).
enum DT : int32_t {
  kUndefined = 0, kFloat = 1, kUint8 = 2, kInt8 = 3, kUint16 = 4, kInt16 = 5, kInt32 = 6, kInt64 = 7,
  kString = 8, kBool = 9, kFloat16 = 10, kDouble = 11, kUint32 = 12, kUint64 = 13, kBFloat16 = 16,
};
const char* dtype_name(int32_t dt);
bool is_float_dtype(int32_t dt);  // float32 / float64 (stored as float)
bool is_int_dtype(int32_t dt);    // every integer type and bool (stored as int64)

// Largest constant the importer will materialise or fold (elements).
inline constexpr int64_t kMaxConstElements = int64_t(1) << 26;

// float -> int64 that rejects NaN/inf/out-of-range values (throws ConstError).
int64_t to_i64(double v);

// Float dtypes keep values in `f`, integer/bool dtypes in `i`; exactly one is filled.
struct Const {
  int32_t dtype = kFloat;
  Shape shape;
  std::vector<float> f;
  std::vector<int64_t> i;

  int64_t size() const { return is_float_dtype(dtype) ? int64_t(f.size()) : int64_t(i.size()); }
  double at(size_t k) const { return is_float_dtype(dtype) ? double(f[k]) : double(i[k]); }
  int64_t at_int(size_t k) const { return is_float_dtype(dtype) ? to_i64(f[k]) : i[k]; }
  std::vector<int64_t> ints() const;
  std::vector<float> floats() const;
};

Const make_ints(Shape shape, std::vector<int64_t> v, int32_t dtype = kInt64);
Const make_floats(Shape shape, std::vector<float> v);
Const cast(const Const& c, int32_t to);  // throws ConstError on an unsupported target

// Thrown by the evaluators; the caller adds node context.
struct ConstError {
  std::string msg;
};

// Elementwise with numpy broadcasting; op is an ONNX op type (Add Sub Mul Div Pow Equal Less
// Greater Min Max Mod And Or Where-less ops). Integer Div truncates; division by zero is an error.
Const binary(const std::string& op, const Const& a, const Const& b);
// Unary: Neg Abs Floor Ceil Sqrt Relu Sigmoid Erf Exp Log Not Reciprocal.
Const unary(const std::string& op, const Const& a);
// Movement (shape-only semantics match ONNX).
Const reshape(const Const& a, Shape s);
Const concat(const std::vector<const Const*>& xs, int64_t axis);
Const gather(const Const& data, const Const& indices, int64_t axis);
Const slice(const Const& a, const std::vector<int64_t>& starts, const std::vector<int64_t>& ends,
            const std::vector<int64_t>& axes, const std::vector<int64_t>& steps);
Const transpose(const Const& a, std::vector<int64_t> perm);
Const where(const Const& c, const Const& a, const Const& b);
Const expand(const Const& a, const Shape& s);

// Resolves an ONNX Reshape target (0 = copy unless allowzero, one -1 inferred).
Shape resolve_reshape(const Shape& in, const std::vector<int64_t>& target, bool allowzero);

// Element count with overflow/limit checking (throws ConstError).
int64_t checked_numel(const Shape& s, int64_t limit = kMaxConstElements);

}  // namespace vilrt::onnx::detail
