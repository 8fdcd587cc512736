// MCAP reader (https://mcap.dev/spec; issue 19 §1): one linear pass over a file from its magic,
// checking every record's bounds, decompressing chunks (zstd, lz4 frame, none) and checking
// their sizes and CRCs, the Data End CRC, the summary CRC and the summary's Statistics against
// what the data section holds. A file cut short (a recorder that was killed) or with a broken
// chunk is read up to the last complete record before the damage: `complete` is false and
// `stopped_at` / `stop_reason` say where and why. Messages come to a callback in file order.
// For `sai-record` (info, cat, export, recover), replay, and importers (sai-skills).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "shared/error.hpp"

namespace sai::mcap {

struct SchemaInfo {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};

struct ChannelInfo {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};

struct AttachmentInfo {
  std::string name, media_type, data;
  std::uint64_t log_time_ns = 0, create_time_ns = 0;
};

struct MessageView {
  const ChannelInfo* channel = nullptr;
  const SchemaInfo* schema = nullptr;  // nullptr: schema id 0 (none)
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::string_view data;  // valid during the callback only
};

struct ScanResult {
  std::string profile, library;
  std::map<std::uint16_t, SchemaInfo> schemas;
  std::map<std::uint16_t, ChannelInfo> channels;
  std::map<std::uint16_t, std::uint64_t> message_counts;  // per channel, as read
  std::vector<AttachmentInfo> attachments;
  std::vector<std::pair<std::string, std::map<std::string, std::string>>> metadata;
  std::uint64_t messages = 0;
  std::uint64_t start_ns = 0, end_ns = 0;  // log times of the first / last message (0: none)
  std::uint64_t chunks = 0;                // complete chunks read
  std::string compression;                 // of the first chunk ("" none)
  bool has_data_end = false;
  bool has_summary = false;  // a Footer with a summary section that checked out
  bool complete = false;     // Footer and closing magic present, every check passed
  std::uint64_t file_size = 0;
  std::uint64_t valid_bytes = 0;  // end of the last complete record before any damage
  std::string stop_reason;        // why reading stopped early ("" when complete)
};

using MessageCallback = std::function<void(const MessageView&)>;

// Reads `path`. Fails only when the file cannot be read or is not MCAP at all (bad magic,
// unsupported compression); damage later in the file ends the pass with complete = false.
Result<ScanResult> scan(const std::filesystem::path& path, const MessageCallback& on_message = {});
// The same over bytes in memory (`name` is used in messages).
Result<ScanResult> scan_bytes(std::string_view bytes, const std::string& name,
                              const MessageCallback& on_message = {});

}  // namespace sai::mcap
