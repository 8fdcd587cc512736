#include "hal/socketcan/sdo_client.hpp"

#include <chrono>
#include <cstdio>

#include "shared/realtime/clock.hpp"

namespace sai::hal::socketcan {

std::string SdoClient::where(int node, std::uint16_t index, std::uint8_t sub) const {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "node %d object 0x%04X:%02X", node, index, sub);
  return buf;
}

Result<void> SdoClient::send(const CanFrame& f) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    const IoResult r = t_.send(f);
    if (r == IoResult::kOk) return {};
    if (r == IoResult::kError) break;
    t_.wait_readable(1);  // TX queue full: give the bus a moment
  }
  return make_error(ErrorCode::kIo, "CAN interface '" + t_.name() + "' refused a frame (bus " +
                                        to_string(t_.bus_state()) +
                                        "); check the cabling, termination and bitrate");
}

bool SdoClient::wait_for(const std::function<bool(const CanFrame&)>& match, int timeout_ms) {
  const std::int64_t deadline = realtime::monotonic_ns() + std::int64_t{timeout_ms} * 1'000'000;
  CanFrame f;
  while (true) {
    while (t_.receive(f) == IoResult::kOk) {
      if (!is_error_frame(f) && match(f)) return true;
      if (other_) other_(f);
    }
    const std::int64_t left_ns = deadline - realtime::monotonic_ns();
    if (left_ns <= 0) return false;
    t_.wait_readable(static_cast<int>(std::max<std::int64_t>(1, left_ns / 1'000'000)));
  }
}

Result<void> SdoClient::nmt(NmtCommand command, int node) { return send(nmt_frame(command, node)); }

Result<CanFrame> SdoClient::exchange(int node, const CanFrame& request, std::uint16_t index,
                                     std::uint8_t sub) {
  if (auto s = send(request); !s) return std::unexpected(s.error());
  CanFrame reply{};
  const std::uint32_t cob = kCobSdoTx + static_cast<std::uint32_t>(node);
  const bool got = wait_for(
      [&](const CanFrame& f) {
        if (cob_id(f) != cob || f.can_dlc != 8) return false;
        reply = f;
        return true;
      },
      timeout_ms_);
  if (!got) {
    CanFrame abort = make_frame(kCobSdoRx + static_cast<std::uint32_t>(node),
                                {0x80, static_cast<std::uint8_t>(index),
                                 static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0, 0});
    put_u32(abort.data + 4, kAbortTimeout);
    (void)t_.send(abort);
    return make_error(ErrorCode::kTimeout, "SDO " + where(node, index, sub) +
                                               ": no answer within " + std::to_string(timeout_ms_) +
                                               " ms; is the node powered, its id right and the "
                                               "bitrate the bus's?");
  }
  if ((reply.data[0] >> 5) == kSdoCsAbort) {
    const std::uint32_t code = get_u32(reply.data + 4);
    char buf[48];
    std::snprintf(buf, sizeof(buf), "abort code 0x%08X", code);
    return make_error(ErrorCode::kIo, "SDO " + where(node, index, sub) + ": the drive answered " +
                                          buf + " (" + describe_abort(code) + ")");
  }
  return reply;
}

Result<std::vector<std::uint8_t>> SdoClient::upload(int node, std::uint16_t index,
                                                    std::uint8_t sub) {
  const std::uint32_t rx = kCobSdoRx + static_cast<std::uint32_t>(node);
  CanFrame req = make_frame(
      rx, {static_cast<std::uint8_t>(kSdoCcsInitUpload << 5), static_cast<std::uint8_t>(index),
           static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0, 0});
  auto r = exchange(node, req, index, sub);
  if (!r) return std::unexpected(r.error());
  const std::uint8_t cmd = r->data[0];
  if ((cmd >> 5) != kSdoScsInitUpload || get_u16(r->data + 1) != index || r->data[3] != sub) {
    return make_error(ErrorCode::kParse,
                      "SDO " + where(node, index, sub) +
                          ": unexpected answer to an upload request (command 0x" +
                          std::to_string(cmd) + ")");
  }
  std::vector<std::uint8_t> out;
  if (cmd & 0x02) {  // expedited
    const int n = (cmd & 0x01) ? 4 - ((cmd >> 2) & 0x03) : 4;
    out.assign(r->data + 4, r->data + 4 + n);
    return out;
  }
  const std::uint32_t size = (cmd & 0x01) ? get_u32(r->data + 4) : 0xFFFFFFFF;
  std::uint8_t toggle = 0;
  while (true) {
    CanFrame seg =
        make_frame(rx, {static_cast<std::uint8_t>((kSdoCcsUploadSegment << 5) | (toggle << 4)), 0,
                        0, 0, 0, 0, 0, 0});
    auto s = exchange(node, seg, index, sub);
    if (!s) return std::unexpected(s.error());
    const std::uint8_t c = s->data[0];
    if ((c >> 5) != kSdoScsUploadSegment || ((c >> 4) & 1) != toggle) {
      return make_error(
          ErrorCode::kParse,
          "SDO " + where(node, index, sub) + ": segment out of order (toggle bit not alternated)");
    }
    const int n = 7 - ((c >> 1) & 0x07);
    out.insert(out.end(), s->data + 1, s->data + 1 + n);
    if (c & 0x01) break;
    if (out.size() > 65536) {
      return make_error(ErrorCode::kParse, "SDO " + where(node, index, sub) + ": more than 64 KiB");
    }
    toggle ^= 1;
  }
  if (size != 0xFFFFFFFF && out.size() != size) {
    return make_error(ErrorCode::kParse, "SDO " + where(node, index, sub) + ": announced " +
                                             std::to_string(size) + " bytes, received " +
                                             std::to_string(out.size()));
  }
  return out;
}

Result<void> SdoClient::download(int node, std::uint16_t index, std::uint8_t sub,
                                 const std::vector<std::uint8_t>& data) {
  const std::uint32_t rx = kCobSdoRx + static_cast<std::uint32_t>(node);
  const auto lo = static_cast<std::uint8_t>(index);
  const auto hi = static_cast<std::uint8_t>(index >> 8);
  if (data.size() <= 4 && !data.empty()) {
    const auto n = static_cast<std::uint8_t>(data.size());
    CanFrame req = make_frame(
        rx, {static_cast<std::uint8_t>((kSdoCcsInitDownload << 5) | ((4 - n) << 2) | 0x03), lo, hi,
             sub, 0, 0, 0, 0});
    // `i < 4` too: gcc 12 at -O3 loses the size check above and warns of a write past data[7].
    for (std::size_t i = 0; i < 4 && i < data.size(); ++i) req.data[4 + i] = data[i];
    auto r = exchange(node, req, index, sub);
    if (!r) return std::unexpected(r.error());
    if ((r->data[0] >> 5) != kSdoScsInitDownload) {
      return make_error(ErrorCode::kParse, "SDO " + where(node, index, sub) +
                                               ": unexpected answer to a download request");
    }
    return {};
  }
  CanFrame init = make_frame(
      rx, {static_cast<std::uint8_t>((kSdoCcsInitDownload << 5) | 0x01), lo, hi, sub, 0, 0, 0, 0});
  put_u32(init.data + 4, static_cast<std::uint32_t>(data.size()));
  auto r = exchange(node, init, index, sub);
  if (!r) return std::unexpected(r.error());
  if ((r->data[0] >> 5) != kSdoScsInitDownload) {
    return make_error(ErrorCode::kParse, "SDO " + where(node, index, sub) +
                                             ": unexpected answer to a segmented download");
  }
  std::uint8_t toggle = 0;
  for (std::size_t pos = 0; pos < data.size() || data.empty();) {
    const std::size_t n = std::min<std::size_t>(7, data.size() - pos);
    const bool last = pos + n >= data.size();
    CanFrame seg =
        make_frame(rx, {static_cast<std::uint8_t>((kSdoCcsDownloadSegment << 5) | (toggle << 4) |
                                                  ((7 - n) << 1) | (last ? 1 : 0)),
                        0, 0, 0, 0, 0, 0, 0});
    for (std::size_t i = 0; i < n; ++i) seg.data[1 + i] = data[pos + i];
    auto s = exchange(node, seg, index, sub);
    if (!s) return std::unexpected(s.error());
    if ((s->data[0] >> 5) != kSdoScsDownloadSegment || ((s->data[0] >> 4) & 1) != toggle) {
      return make_error(ErrorCode::kParse,
                        "SDO " + where(node, index, sub) + ": segment acknowledged out of order");
    }
    pos += n;
    toggle ^= 1;
    if (last) break;
  }
  return {};
}

Result<std::uint32_t> SdoClient::read_u32(int node, std::uint16_t index, std::uint8_t sub) {
  auto d = upload(node, index, sub);
  if (!d) return std::unexpected(d.error());
  if (d->empty() || d->size() > 4) {
    return make_error(ErrorCode::kParse, "SDO " + where(node, index, sub) + ": " +
                                             std::to_string(d->size()) + " bytes, expected 1..4");
  }
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < d->size(); ++i) v |= static_cast<std::uint32_t>((*d)[i]) << (8 * i);
  return v;
}

Result<std::string> SdoClient::read_string(int node, std::uint16_t index, std::uint8_t sub) {
  auto d = upload(node, index, sub);
  if (!d) return std::unexpected(d.error());
  return std::string(d->begin(), d->end());
}

Result<void> SdoClient::write(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                              int size) {
  std::vector<std::uint8_t> d(static_cast<std::size_t>(size));
  for (int i = 0; i < size; ++i)
    d[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(value >> (8 * i));
  return download(node, index, sub, d);
}

Result<void> SdoClient::write_verify(int node, std::uint16_t index, std::uint8_t sub,
                                     std::uint32_t value, int size) {
  if (auto w = write(node, index, sub, value, size); !w) return w;
  auto back = read_u32(node, index, sub);
  if (!back) return std::unexpected(back.error());
  const std::uint32_t mask = size >= 4 ? 0xFFFFFFFFu : ((1u << (8 * size)) - 1u);
  if ((*back & mask) != (value & mask)) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), ": wrote 0x%X, read back 0x%X", value & mask, *back & mask);
    return make_error(ErrorCode::kFault, "SDO " + where(node, index, sub) + buf +
                                             "; the drive did not keep the configuration");
  }
  return {};
}

}  // namespace sai::hal::socketcan
