// MCAP record opcodes and little-endian field encoding (https://mcap.dev/spec), shared by the
// writer and the reader. Internal to shared/mcap.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include <zlib.h>

namespace sai::mcap::format {

inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline void put_u8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
template <class T>
inline void put_le(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
inline void put_u16(std::string& s, std::uint16_t v) { put_le(s, v); }
inline void put_u32(std::string& s, std::uint32_t v) { put_le(s, v); }
inline void put_u64(std::string& s, std::uint64_t v) { put_le(s, v); }
inline void put_str(std::string& s, std::string_view v) {
  put_u32(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
// A record: opcode, u64 content length, content.
inline std::string record(Op op, std::string_view content) {
  std::string r;
  r.reserve(9 + content.size());
  put_u8(r, op);
  put_u64(r, content.size());
  r.append(content);
  return r;
}

template <class T>
inline T get_le(const char* p) {
  T v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    v |= static_cast<T>(static_cast<std::uint8_t>(p[i])) << (8 * i);
  }
  return v;
}

// CRC-32 (MCAP's checksum: zlib's crc32) of b, continuing from crc; zlib takes uInt lengths, so
// large buffers go in pieces.
inline std::uint32_t crc32_update(std::uint32_t crc, std::string_view b) {
  while (!b.empty()) {
    const std::size_t n = std::min<std::size_t>(b.size(), 1u << 30);
    crc = static_cast<std::uint32_t>(
        ::crc32(crc, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(n)));
    b.remove_prefix(n);
  }
  return crc;
}

}  // namespace sai::mcap::format
