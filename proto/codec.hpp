// Wire codec of the SAI protocol (DESIGN.md §7): every received frame goes through decode(),
// which enforces the size cap, parses, checks the protocol version and that a body is set, and
// (check_finite) that no double anywhere in the frame is NaN or Inf. Failures come back as a
// wire Error {code, message} ready to be sent as the reply, never as an exception.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <string>

#include "sai/v1/sai.pb.h"

namespace sai::proto {

inline constexpr std::uint32_t kProtocolVersion = 1;
inline constexpr std::size_t kMaxFrameBytes = 64 * 1024;

template <class T>
using WireResult = std::expected<T, v1::Error>;

v1::Error wire_error(v1::Error::Code code, std::string message);

// Size cap, parse, version, body set, all doubles finite.
WireResult<v1::Frame> decode(const void* data, std::size_t size,
                             std::size_t max_bytes = kMaxFrameBytes);

// First non-finite double field in `msg` (recursively), as "field.path"; empty when all finite.
std::string first_non_finite(const google::protobuf::Message& msg);

// Fills the header (stamp = now, version = kProtocolVersion).
void stamp(v1::Frame& f, const std::string& source, std::uint64_t seq);
std::string encode(const v1::Frame& f);

const char* body_name(const v1::Frame& f);

}  // namespace sai::proto
