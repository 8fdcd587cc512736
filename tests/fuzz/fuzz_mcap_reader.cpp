// shared/mcap's reader on arbitrary bytes (recordings are files users hand around): it never
// crashes, never reads out of bounds, and what it reports is consistent: the readable prefix is
// inside the input, the per-channel counts add up to the messages delivered, and a file it calls
// complete was read to its last byte.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "shared/mcap/mcap_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::uint64_t delivered = 0;
  auto r = sai::mcap::scan_bytes(std::string_view(reinterpret_cast<const char*>(data), size),
                                 "fuzz", [&](const sai::mcap::MessageView& m) {
                                   SAI_FUZZ_CHECK(m.channel != nullptr);
                                   ++delivered;
                                 });
  if (!r) {
    SAI_FUZZ_CHECK(!r.error().message.empty());
    return 0;
  }
  SAI_FUZZ_CHECK(r->valid_bytes <= size);
  SAI_FUZZ_CHECK(r->messages == delivered);
  std::uint64_t sum = 0;
  for (const auto& [id, n] : r->message_counts) sum += n;
  SAI_FUZZ_CHECK(sum == delivered);
  SAI_FUZZ_CHECK(!r->complete || r->valid_bytes == size);
  SAI_FUZZ_CHECK(r->complete || !r->stop_reason.empty());
  return 0;
}
