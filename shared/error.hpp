// sai::Error and sai::Result: how errors cross API boundaries (DESIGN.md §9).
// Messages say what was wrong, with which value, and what to do about it.
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <utility>

namespace sai {

enum class ErrorCode {
  kInvalidArgument,  // a value out of range, NaN, wrong type
  kNotFound,         // missing file, unknown id or field
  kParse,            // malformed file or message
  kIo,               // read/write failed
  kPermission,       // privileges missing (RT scheduling, mlock)
  kUnsupported,      // feature not available on this system
  kTimeout,
  kFault,  // hardware or safety fault
  kInternal,
};

std::string_view to_string(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

template <class T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> make_error(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace sai
