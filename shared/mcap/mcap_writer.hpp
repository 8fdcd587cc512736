// MCAP writer (https://mcap.dev/spec, format version 0; issue 19 §1): magic, Header, Schema and
// Channel records, Messages collected into Chunks (zstd, lz4 frame or uncompressed) each
// followed by its Message Index records, Attachments, Metadata, then Data End (CRC-32 of the
// data section), the Summary section (schemas, channels, Statistics, Chunk / Attachment /
// Metadata indexes, Summary Offsets), the Footer (summary CRC) and the closing magic.
// Promises: records go to the sink in file order as they are complete, so a writer that dies
// leaves a file readable up to its last complete chunk (Reader::scan, `sai-record recover`);
// every message is in exactly one chunk; message indexes and chunk indexes point at the bytes
// written. Nothing here knows protobuf: schemas and messages are bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "shared/error.hpp"

namespace sai::mcap {

enum class Compression { kNone, kZstd, kLz4 };
// "" (none), "zstd", "lz4": the names the MCAP spec uses.
std::string_view compression_name(Compression c);
Result<Compression> parse_compression(std::string_view name);

struct WriterOptions {
  Compression compression = Compression::kZstd;
  std::size_t chunk_size = 256 * 1024;  // uncompressed bytes that close a chunk
  std::string profile;                  // Header.profile ("" = none)
  std::string library = "sai";
};

// Where the bytes go; must write all of them or fail.
using Sink = std::function<Result<void>(std::string_view)>;

struct WriterStats {
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;  // complete chunks written
  std::uint64_t bytes = 0;   // written to the sink
  std::uint64_t message_start_ns = 0;
  std::uint64_t message_end_ns = 0;
};

class Writer {
 public:
  // Writes the magic and the Header.
  static Result<std::unique_ptr<Writer>> open(Sink sink, WriterOptions options = {});
  ~Writer();

  // Ids start at 1 (schema 0 means "no schema" in MCAP). Written to the sink at once.
  Result<std::uint16_t> add_schema(std::string_view name, std::string_view encoding,
                                   std::string_view data);
  Result<std::uint16_t> add_channel(std::uint16_t schema_id, std::string_view topic,
                                    std::string_view message_encoding,
                                    const std::map<std::string, std::string>& metadata = {});
  // Appends to the open chunk (closing it first when it is full).
  Result<void> write_message(std::uint16_t channel_id, std::uint32_t sequence,
                             std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                             std::string_view data);
  Result<void> add_attachment(std::string_view name, std::string_view media_type,
                              std::uint64_t log_time_ns, std::uint64_t create_time_ns,
                              std::string_view data);
  Result<void> add_metadata(std::string_view name, const std::map<std::string, std::string>& m);
  // Writes the open chunk (if it holds anything) and its message indexes now.
  Result<void> flush_chunk();
  std::size_t pending_chunk_bytes() const { return chunk_.size(); }
  // flush_chunk, Data End, Summary, Footer, magic. Nothing may be written after.
  Result<void> close();
  const WriterStats& stats() const { return stats_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns = 0, end_ns = 0, offset = 0, length = 0;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length = 0, compressed_size = 0, uncompressed_size = 0;
  };
  struct IndexEntry {
    std::uint64_t log_time_ns = 0, offset = 0;
  };
  Writer(Sink sink, WriterOptions options);
  Result<void> emit(std::string_view bytes);  // to the sink, CRC and offset tracked

  Sink sink_;
  WriterOptions options_;
  WriterStats stats_;
  bool closed_ = false;
  std::uint32_t data_crc_ = 0;  // running CRC-32 of the data section
  std::uint64_t offset_ = 0;
  std::vector<std::string> schema_records_, channel_records_;  // serialised, for the summary
  std::vector<std::string> attachment_indexes_, metadata_indexes_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint16_t next_schema_ = 1, next_channel_ = 0;
  // The open chunk: uncompressed records and per-channel message index.
  std::string chunk_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::map<std::uint16_t, std::vector<IndexEntry>> chunk_index_;
};

// A sink on a new file: created with O_CREAT|O_EXCL (an existing recording is never
// overwritten), every write checked; `sync` fsyncs after each write.
Result<Sink> file_sink(const std::filesystem::path& path, bool sync = false);

}  // namespace sai::mcap
