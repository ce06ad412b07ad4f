// vilrt/error.h — the one error type of the project.
//
// Every failure a user can cause (bad file, bad model, bad shape, missing device) is thrown as
// vilrt::Error with a category and a message that names the thing at fault (file, node index and
// name, op, field). Internal invariants use the same type with Category::Internal.
// Thread-safety: value type, no shared state.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace vilrt {

enum class ErrorCategory {
  InvalidArgument,  // caller passed something wrong (name, shape, dtype, option)
  InvalidModel,     // a graph/model/plan that fails verification
  Unsupported,      // valid input that vilrt does not implement (op, attribute, dtype, dynamic dim)
  Io,               // file missing, unreadable, truncated
  Device,           // no device, missing feature, device lost
  Internal,         // a bug in vilrt
};

const char* to_string(ErrorCategory c) noexcept;

class Error : public std::runtime_error {
 public:
  Error(ErrorCategory category, std::string message)
      : std::runtime_error(std::string(to_string(category)) + ": " + message),
        category_(category),
        message_(std::move(message)) {}
  ErrorCategory category() const noexcept { return category_; }
  // The message without the category prefix.
  const std::string& message() const noexcept { return message_; }

 private:
  ErrorCategory category_;
  std::string message_;
};

template <typename... Args>
[[noreturn]] void fail(ErrorCategory c, fmt::format_string<Args...> f, Args&&... args) {
  throw Error(c, fmt::format(f, std::forward<Args>(args)...));
}

inline const char* to_string(ErrorCategory c) noexcept {
  switch (c) {
    case ErrorCategory::InvalidArgument: return "invalid argument";
    case ErrorCategory::InvalidModel: return "invalid model";
    case ErrorCategory::Unsupported: return "unsupported";
    case ErrorCategory::Io: return "i/o error";
    case ErrorCategory::Device: return "device error";
    case ErrorCategory::Internal: return "internal error";
  }
  return "error";
}

}  // namespace vilrt
