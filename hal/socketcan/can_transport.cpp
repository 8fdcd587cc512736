#include "hal/socketcan/can_transport.hpp"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace sai::hal::socketcan {

const char* to_string(BusState s) {
  switch (s) {
    case BusState::kActive:
      return "error-active";
    case BusState::kWarning:
      return "error-warning";
    case BusState::kPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "unknown";
}

CanFrame make_frame(std::uint32_t cob_id, std::initializer_list<std::uint8_t> data) {
  CanFrame f{};
  f.can_id = cob_id & CAN_SFF_MASK;
  std::uint8_t n = 0;
  for (std::uint8_t b : data) {
    if (n == CAN_MAX_DLEN) break;
    f.data[n++] = b;
  }
  f.can_dlc = n;
  return f;
}

int frame_bits(int data_bytes, bool worst_case_stuffing) {
  // SOF 1, id 11, RTR 1, IDE 1, r0 1, DLC 4, data 8n, CRC 15 (34 + 8n bits are stuffed), CRC
  // delimiter 1, ACK 2, EOF 7, interframe space 3.
  const int n = data_bytes < 0 ? 0 : (data_bytes > 8 ? 8 : data_bytes);
  const int bits = 47 + 8 * n;
  return worst_case_stuffing ? bits + (34 + 8 * n - 1) / 4 : bits;
}

bool CanTransport::wait_readable(int timeout_ms) const noexcept {
  pollfd p{fd(), POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  return r > 0 && (p.revents & POLLIN) != 0;
}

void CanTransport::note_error_frame(const CanFrame& f) noexcept {
  counters_.rx_error_frames.fetch_add(1, std::memory_order_relaxed);
  const std::uint32_t cls = f.can_id & CAN_ERR_MASK;
  if ((cls & CAN_ERR_BUSOFF) != 0) {
    bus_state_.store(BusState::kBusOff, std::memory_order_release);
    counters_.bus_off_events.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if ((cls & CAN_ERR_RESTARTED) != 0) {
    bus_state_.store(BusState::kActive, std::memory_order_release);
    return;
  }
  if ((cls & CAN_ERR_CRTL) != 0 && f.can_dlc >= 2) {
    const std::uint8_t c = f.data[1];
    if ((c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0) {
      if (bus_state_.load(std::memory_order_acquire) != BusState::kBusOff) {
        bus_state_.store(BusState::kPassive, std::memory_order_release);
      }
      counters_.passive_events.fetch_add(1, std::memory_order_relaxed);
    } else if ((c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0) {
      if (bus_state_.load(std::memory_order_acquire) == BusState::kActive) {
        bus_state_.store(BusState::kWarning, std::memory_order_release);
      }
    } else if ((c & CAN_ERR_CRTL_ACTIVE) != 0) {
      bus_state_.store(BusState::kActive, std::memory_order_release);
    }
  }
}

IoResult CanTransport::send_fd(int fd, const CanFrame& frame) noexcept {
  const ssize_t n = ::send(fd, &frame, sizeof(frame), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof(frame))) {
    counters_.tx_frames.fetch_add(1, std::memory_order_relaxed);
    return IoResult::kOk;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    counters_.tx_would_block.fetch_add(1, std::memory_order_relaxed);
    return IoResult::kWouldBlock;
  }
  counters_.tx_errors.fetch_add(1, std::memory_order_relaxed);
  return IoResult::kError;
}

IoResult CanTransport::receive_fd(int fd, CanFrame& frame) noexcept {
  const ssize_t n = ::recv(fd, &frame, sizeof(frame), MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof(frame))) {
    if (is_error_frame(frame)) {
      note_error_frame(frame);
    } else {
      counters_.rx_frames.fetch_add(1, std::memory_order_relaxed);
    }
    return IoResult::kOk;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return IoResult::kEmpty;
  if (n < 0 && errno == EINTR) return IoResult::kEmpty;
  counters_.rx_errors.fetch_add(1, std::memory_order_relaxed);
  return IoResult::kError;  // short record or a closed peer (n == 0)
}

int CanTransport::send_batch(const CanFrame* frames, int n) noexcept {
  n = std::min(n, kMaxBatch);
  if (n <= 0) return 0;
  mmsghdr msgs[kMaxBatch];
  iovec iov[kMaxBatch];
  std::memset(msgs, 0, sizeof(mmsghdr) * static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    iov[i].iov_base = const_cast<CanFrame*>(&frames[i]);
    iov[i].iov_len = sizeof(CanFrame);
    msgs[i].msg_hdr.msg_iov = &iov[i];
    msgs[i].msg_hdr.msg_iovlen = 1;
  }
  const int r = ::sendmmsg(fd(), msgs, static_cast<unsigned>(n), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (r < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS) {
      counters_.tx_would_block.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
      return 0;
    }
    counters_.tx_errors.fetch_add(1, std::memory_order_relaxed);
    return -1;
  }
  counters_.tx_frames.fetch_add(static_cast<std::uint64_t>(r), std::memory_order_relaxed);
  if (r < n)
    counters_.tx_would_block.fetch_add(static_cast<std::uint64_t>(n - r),
                                       std::memory_order_relaxed);
  return r;
}

int CanTransport::receive_batch(CanFrame* frames, int max) noexcept {
  max = std::min(max, kMaxBatch);
  if (max <= 0) return 0;
  mmsghdr msgs[kMaxBatch];
  iovec iov[kMaxBatch];
  std::memset(msgs, 0, sizeof(mmsghdr) * static_cast<std::size_t>(max));
  for (int i = 0; i < max; ++i) {
    iov[i].iov_base = &frames[i];
    iov[i].iov_len = sizeof(CanFrame);
    msgs[i].msg_hdr.msg_iov = &iov[i];
    msgs[i].msg_hdr.msg_iovlen = 1;
  }
  const int r = ::recvmmsg(fd(), msgs, static_cast<unsigned>(max), MSG_DONTWAIT, nullptr);
  if (r < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
    counters_.rx_errors.fetch_add(1, std::memory_order_relaxed);
    return -1;
  }
  int out = 0;
  for (int i = 0; i < r; ++i) {
    if (msgs[i].msg_len != sizeof(CanFrame)) {
      counters_.rx_errors.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (is_error_frame(frames[i])) {
      note_error_frame(frames[i]);
    } else {
      counters_.rx_frames.fetch_add(1, std::memory_order_relaxed);
    }
    if (out != i) frames[out] = frames[i];
    ++out;
  }
  if (r == 0) return -1;  // never for a non-blocking recvmmsg unless the peer closed
  return out;
}

// --- SocketCanTransport ---

Result<std::unique_ptr<SocketCanTransport>> SocketCanTransport::open(const std::string& interface) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CAN interface name '" + interface + "' must have 1.." +
                          std::to_string(IFNAMSIZ - 1) + " characters (e.g. can0, vcan0)");
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    return make_error(ErrorCode::kUnsupported,
                      "cannot open a raw CAN socket for '" + interface + "': " + std::strerror(e) +
                          (e == EAFNOSUPPORT || e == EPROTONOSUPPORT
                               ? " (this kernel has no PF_CAN: load the can and can_raw modules, "
                                 "or use interface: emulator to run the drives in-process)"
                               : ""));
  }
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, interface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    ::close(fd);
    return make_error(ErrorCode::kNotFound,
                      "CAN interface '" + interface + "': " + std::strerror(e) +
                          "; create it (ip link add dev vcan0 type vcan) or bring up the "
                          "adapter (ip link set can0 up type can bitrate 1000000)");
  }
  const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF |
                                  CAN_ERR_RESTARTED | CAN_ERR_BUSERROR | CAN_ERR_ACK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) < 0) {
    const int e = errno;
    ::close(fd);
    return make_error(ErrorCode::kIo, "CAN interface '" + interface +
                                          "': cannot enable error frames (CAN_RAW_ERR_FILTER): " +
                                          std::strerror(e));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
    const int e = errno;
    ::close(fd);
    return make_error(ErrorCode::kIo, "CAN interface '" + interface + "': bind failed: " +
                                          std::strerror(e) + "; is the interface up?");
  }
  return std::unique_ptr<SocketCanTransport>(new SocketCanTransport(fd, interface));
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

IoResult SocketCanTransport::send(const CanFrame& frame) noexcept { return send_fd(fd_, frame); }
IoResult SocketCanTransport::receive(CanFrame& frame) noexcept { return receive_fd(fd_, frame); }

// --- SocketPairTransport ---

Result<std::pair<std::unique_ptr<SocketPairTransport>, std::unique_ptr<SocketPairTransport>>>
SocketPairTransport::create_pair(const std::string& name) {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds) < 0) {
    return make_error(ErrorCode::kIo, std::string("socketpair(AF_UNIX, SOCK_SEQPACKET) failed: ") +
                                          std::strerror(errno));
  }
  // Room for bursts (a full SDO segment train or a few cycles of PDOs) without dropping.
  const int buf = 1 << 20;
  for (int fd : fds) {
    ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof(buf));
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof(buf));
  }
  return std::pair{
      std::unique_ptr<SocketPairTransport>(new SocketPairTransport(fds[0], name + ".a")),
      std::unique_ptr<SocketPairTransport>(new SocketPairTransport(fds[1], name + ".b"))};
}

SocketPairTransport::~SocketPairTransport() {
  if (fd_ >= 0) ::close(fd_);
}

IoResult SocketPairTransport::send(const CanFrame& frame) noexcept { return send_fd(fd_, frame); }
IoResult SocketPairTransport::receive(CanFrame& frame) noexcept { return receive_fd(fd_, frame); }

}  // namespace sai::hal::socketcan
