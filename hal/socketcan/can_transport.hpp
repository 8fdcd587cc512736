// CanTransport: raw CAN frames in and out (Linux `struct can_frame`, classic CAN, 11-bit ids).
// Two implementations behind one interface:
//   SocketCanTransport  a PF_CAN / SOCK_RAW / CAN_RAW socket bound to an interface (can0, vcan0),
//                       non-blocking, with error frames enabled (CAN_RAW_ERR_FILTER) so that
//                       error-passive and bus-off are reported;
//   SocketPairTransport one end of an AF_UNIX SOCK_SEQPACKET socket pair carrying the same
//                       16-byte can_frame records (error frames included), for the in-process
//                       drive emulator and for tests on kernels without PF_CAN.
// send() and receive() never block, never allocate and take no locks: they are one syscall each
// and may run on the servo thread. Error frames are consumed by receive() and turned into
// bus_state() (they are also returned, so a bus monitor can print them).
#pragma once

#include <linux/can.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "shared/error.hpp"

namespace sai::hal::socketcan {

using CanFrame = ::can_frame;

enum class BusState : std::uint8_t { kActive = 0, kWarning, kPassive, kBusOff };
const char* to_string(BusState s);

enum class IoResult : std::uint8_t { kOk = 0, kEmpty, kWouldBlock, kError };

struct TransportCounters {
  std::atomic<std::uint64_t> tx_frames{0};
  std::atomic<std::uint64_t> rx_frames{0};
  std::atomic<std::uint64_t> rx_error_frames{0};
  std::atomic<std::uint64_t> tx_would_block{0};  // TX queue full: frame dropped
  std::atomic<std::uint64_t> tx_errors{0};
  std::atomic<std::uint64_t> rx_errors{0};
  std::atomic<std::uint64_t> bus_off_events{0};
  std::atomic<std::uint64_t> passive_events{0};
};

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  // Queues one frame. kWouldBlock when the TX queue is full (the frame is dropped), kError when
  // the interface refuses it (down, bus-off).
  virtual IoResult send(const CanFrame& frame) noexcept = 0;
  // Next received frame (data or error frame), kEmpty when none is waiting.
  virtual IoResult receive(CanFrame& frame) noexcept = 0;
  // Up to kMaxBatch frames in one syscall each way (sendmmsg / recvmmsg): the servo cycle's
  // RPDOs + SYNC, and the drain of its TPDOs. send_batch returns how many were queued (the rest
  // were dropped: TX queue full, counted) or -1 on an error; receive_batch how many were read
  // (0: none waiting) or -1 on an error. Error frames are decoded as in receive().
  static constexpr int kMaxBatch = 32;
  int send_batch(const CanFrame* frames, int n) noexcept;
  int receive_batch(CanFrame* frames, int max) noexcept;
  // File descriptor to poll() for input (non-RT users: SDO client, emulator, tools).
  virtual int fd() const noexcept = 0;
  virtual const std::string& name() const noexcept = 0;
  BusState bus_state() const noexcept { return bus_state_.load(std::memory_order_acquire); }
  const TransportCounters& counters() const noexcept { return counters_; }
  // Waits up to timeout_ms for a readable frame (non-RT). False on timeout.
  bool wait_readable(int timeout_ms) const noexcept;

 protected:
  // Updates bus_state() from an error frame (CAN_ERR_FLAG set).
  void note_error_frame(const CanFrame& frame) noexcept;
  IoResult send_fd(int fd, const CanFrame& frame) noexcept;
  IoResult receive_fd(int fd, CanFrame& frame) noexcept;

  std::atomic<BusState> bus_state_{BusState::kActive};
  TransportCounters counters_;
};

class SocketCanTransport : public CanTransport {
 public:
  // Opens and binds a raw CAN socket on `interface`; errors say what failed and what to do
  // (no PF_CAN in the kernel, no such interface, interface down).
  static Result<std::unique_ptr<SocketCanTransport>> open(const std::string& interface);
  ~SocketCanTransport() override;
  IoResult send(const CanFrame& frame) noexcept override;
  IoResult receive(CanFrame& frame) noexcept override;
  int fd() const noexcept override { return fd_; }
  const std::string& name() const noexcept override { return name_; }

 private:
  SocketCanTransport(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  int fd_;
  std::string name_;
};

class SocketPairTransport : public CanTransport {
 public:
  // Two connected ends; frames sent on one are received on the other.
  static Result<
      std::pair<std::unique_ptr<SocketPairTransport>, std::unique_ptr<SocketPairTransport>>>
  create_pair(const std::string& name = "socketpair");
  ~SocketPairTransport() override;
  IoResult send(const CanFrame& frame) noexcept override;
  IoResult receive(CanFrame& frame) noexcept override;
  int fd() const noexcept override { return fd_; }
  const std::string& name() const noexcept override { return name_; }

 private:
  SocketPairTransport(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  int fd_;
  std::string name_;
};

// Frame helpers.
CanFrame make_frame(std::uint32_t cob_id, std::initializer_list<std::uint8_t> data);
inline std::uint32_t cob_id(const CanFrame& f) { return f.can_id & CAN_SFF_MASK; }
inline bool is_error_frame(const CanFrame& f) { return (f.can_id & CAN_ERR_FLAG) != 0; }
// Bits a classic CAN frame with an 11-bit identifier and `data_bytes` data bytes occupies on the
// wire including the 3-bit interframe space: 47 + 8n without stuffing, plus the worst-case stuff
// bits (one per 4 bits of the 34 + 8n stuffed bits) when `worst_case_stuffing`.
int frame_bits(int data_bytes, bool worst_case_stuffing);

}  // namespace sai::hal::socketcan
