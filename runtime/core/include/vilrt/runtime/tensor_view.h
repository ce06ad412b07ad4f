// vilrt/runtime/tensor_view.h — non-owning views of caller memory passed to an ExecutionContext.
//
// Ownership: a view never owns its memory; the caller keeps it alive (and, for an output, does not
// touch it) until the ExecutionContext::run() that uses it has returned.
// Thread-safety: value types. Failure: none here; the context checks name, shape and dtype.
#pragma once

#include <cstddef>
#include <cstdint>

#include "vilrt/tensor.h"

namespace vilrt::rt {

// Element type of caller memory. The plan's inputs and outputs are FP32; the other values exist so
// that a wrong type is reported as such instead of being reinterpreted.
enum class ElementType : uint8_t { F32, F16, I32, I64, U8 };
const char* to_string(ElementType t) noexcept;
size_t element_size(ElementType t) noexcept;

struct ConstTensorView {
  const void* data = nullptr;
  Shape shape;
  ElementType type = ElementType::F32;

  ConstTensorView() = default;
  ConstTensorView(const void* d, Shape s, ElementType t) : data(d), shape(std::move(s)), type(t) {}
  ConstTensorView(const float* d, Shape s) : data(d), shape(std::move(s)), type(ElementType::F32) {}
  explicit ConstTensorView(const Tensor& t) : data(t.ptr()), shape(t.shape), type(ElementType::F32) {}
};

struct TensorView {
  void* data = nullptr;
  Shape shape;
  ElementType type = ElementType::F32;

  TensorView() = default;
  TensorView(void* d, Shape s, ElementType t) : data(d), shape(std::move(s)), type(t) {}
  TensorView(float* d, Shape s) : data(d), shape(std::move(s)), type(ElementType::F32) {}
  explicit TensorView(Tensor& t) : data(t.ptr()), shape(t.shape), type(ElementType::F32) {}
};

inline const char* to_string(ElementType t) noexcept {
  switch (t) {
    case ElementType::F32: return "f32";
    case ElementType::F16: return "f16";
    case ElementType::I32: return "i32";
    case ElementType::I64: return "i64";
    case ElementType::U8: return "u8";
  }
  return "?";
}

inline size_t element_size(ElementType t) noexcept {
  switch (t) {
    case ElementType::F32: case ElementType::I32: return 4;
    case ElementType::F16: return 2;
    case ElementType::I64: return 8;
    case ElementType::U8: return 1;
  }
  return 0;
}

}  // namespace vilrt::rt
