// proto::decode, the receive path of both sai-host's gateway and sai-rt's comms thread: size cap,
// parse, version, body, finite numbers. Whatever it accepts is finite and survives a round trip.
#include <cstddef>
#include <cstdint>

#include <google/protobuf/stubs/logging.h>

#include "fuzz_util.hpp"
#include "proto/codec.hpp"

// protobuf logs every string field with invalid UTF-8 it parses (to stderr); quiet here.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto f = sai::proto::decode(data, size);
  if (!f) {
    SAI_FUZZ_CHECK(!f.error().message().empty());
    return 0;
  }
  SAI_FUZZ_CHECK(sai::proto::first_non_finite(*f).empty());
  SAI_FUZZ_CHECK(sai::proto::body_name(*f) != nullptr);
  const std::string again = sai::proto::encode(*f);
  auto g = sai::proto::decode(again.data(), again.size(), again.size() + 1);
  SAI_FUZZ_CHECK(g.has_value());
  return 0;
}
