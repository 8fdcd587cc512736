// SdoClient: the CiA 301 SDO client (expedited and segmented upload/download, abort codes
// decoded), plus NMT commands and waiting for frames. Blocking with timeouts, so for start-up and
// tools only, never the servo thread. Frames that arrive while it waits and are not its answer go
// to the `other` callback (the master keeps track of boot-ups, heartbeats and EMCYs with it).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hal/socketcan/can_transport.hpp"
#include "hal/socketcan/canopen.hpp"
#include "shared/error.hpp"

namespace sai::hal::socketcan {

class SdoClient {
 public:
  using FrameHandler = std::function<void(const CanFrame&)>;
  SdoClient(CanTransport& transport, int timeout_ms, FrameHandler other = {})
      : t_(transport), timeout_ms_(timeout_ms), other_(std::move(other)) {}

  Result<std::vector<std::uint8_t>> upload(int node, std::uint16_t index, std::uint8_t sub);
  Result<void> download(int node, std::uint16_t index, std::uint8_t sub,
                        const std::vector<std::uint8_t>& data);

  Result<std::uint32_t> read_u32(int node, std::uint16_t index, std::uint8_t sub);
  Result<std::string> read_string(int node, std::uint16_t index, std::uint8_t sub);
  // Writes `size` (1, 2 or 4) little-endian bytes of `value`.
  Result<void> write(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                     int size);
  // Writes, reads back and compares; the error says what was written and what came back.
  Result<void> write_verify(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                            int size);

  Result<void> nmt(NmtCommand command, int node);
  // Receives until `match` returns true or timeout_ms pass (other frames go to `other`).
  bool wait_for(const std::function<bool(const CanFrame&)>& match, int timeout_ms);
  void set_timeout_ms(int ms) { timeout_ms_ = ms; }

 private:
  Result<CanFrame> exchange(int node, const CanFrame& request, std::uint16_t index,
                            std::uint8_t sub);
  Result<void> send(const CanFrame& f);
  std::string where(int node, std::uint16_t index, std::uint8_t sub) const;

  CanTransport& t_;
  int timeout_ms_;
  FrameHandler other_;
};

}  // namespace sai::hal::socketcan
