#include "proto/codec.hpp"

#include <cmath>
#include <vector>

#include "shared/realtime/clock.hpp"

namespace sai::proto {

v1::Error wire_error(v1::Error::Code code, std::string message) {
  v1::Error e;
  e.set_code(code);
  e.set_message(std::move(message));
  return e;
}

namespace {

std::string find_non_finite(const google::protobuf::Message& msg, const std::string& prefix) {
  using google::protobuf::FieldDescriptor;
  const auto* refl = msg.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  refl->ListFields(msg, &fields);
  for (const auto* f : fields) {
    const std::string name = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
      if (f->is_repeated()) {
        for (int i = 0; i < refl->FieldSize(msg, f); ++i) {
          if (!std::isfinite(refl->GetRepeatedDouble(msg, f, i))) {
            return name + "[" + std::to_string(i) + "]";
          }
        }
      } else if (!std::isfinite(refl->GetDouble(msg, f))) {
        return name;
      }
    } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_FLOAT) {
      if (f->is_repeated()) {
        for (int i = 0; i < refl->FieldSize(msg, f); ++i) {
          if (!std::isfinite(refl->GetRepeatedFloat(msg, f, i))) {
            return name + "[" + std::to_string(i) + "]";
          }
        }
      } else if (!std::isfinite(refl->GetFloat(msg, f))) {
        return name;
      }
    } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int i = 0; i < refl->FieldSize(msg, f); ++i) {
          auto r = find_non_finite(refl->GetRepeatedMessage(msg, f, i),
                                   name + "[" + std::to_string(i) + "]");
          if (!r.empty()) return r;
        }
      } else {
        auto r = find_non_finite(refl->GetMessage(msg, f), name);
        if (!r.empty()) return r;
      }
    }
  }
  return {};
}

}  // namespace

std::string first_non_finite(const google::protobuf::Message& msg) {
  return find_non_finite(msg, "");
}

WireResult<v1::Frame> decode(const void* data, std::size_t size, std::size_t max_bytes) {
  if (size == 0) {
    return std::unexpected(wire_error(
        v1::Error::MALFORMED, "empty message; send one serialized sai.v1.Frame per message"));
  }
  if (size > max_bytes) {
    return std::unexpected(wire_error(
        v1::Error::TOO_LARGE, "frame of " + std::to_string(size) + " bytes exceeds the cap of " +
                                  std::to_string(max_bytes) + " bytes; split or shorten it"));
  }
  v1::Frame f;
  if (!f.ParseFromArray(data, static_cast<int>(size))) {
    return std::unexpected(
        wire_error(v1::Error::MALFORMED, "could not parse " + std::to_string(size) +
                                             " bytes as sai.v1.Frame (truncated or not protobuf); "
                                             "serialize a Frame from proto/sai/v1/sai.proto"));
  }
  if (!f.has_header() || f.header().version() != kProtocolVersion) {
    const std::uint32_t v = f.has_header() ? f.header().version() : 0;
    return std::unexpected(wire_error(
        v1::Error::BAD_VERSION,
        "protocol version " + std::to_string(v) +
            " is not supported; set header.version = " + std::to_string(kProtocolVersion)));
  }
  if (f.body_case() == v1::Frame::BODY_NOT_SET) {
    return std::unexpected(wire_error(v1::Error::MALFORMED,
                                      "frame has no body (or an unknown one from a newer "
                                      "protocol); set one of Frame.body"));
  }
  const std::string bad = first_non_finite(f);
  if (!bad.empty()) {
    return std::unexpected(wire_error(
        v1::Error::NOT_FINITE, "field '" + bad + "' is NaN or infinite; send finite numbers"));
  }
  return f;
}

void stamp(v1::Frame& f, const std::string& source, std::uint64_t seq) {
  auto* h = f.mutable_header();
  h->set_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
  h->set_seq(seq);
  h->set_source(source);
  h->set_version(kProtocolVersion);
}

std::string encode(const v1::Frame& f) {
  std::string s;
  f.SerializeToString(&s);
  return s;
}

const char* body_name(const v1::Frame& f) {
  if (f.body_case() == v1::Frame::BODY_NOT_SET) return "none";
  const auto* d = v1::Frame::descriptor()->FindFieldByNumber(static_cast<int>(f.body_case()));
  return d != nullptr ? d->name().c_str() : "unknown";
}

}  // namespace sai::proto
