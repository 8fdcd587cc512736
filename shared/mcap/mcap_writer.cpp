#include "shared/mcap/mcap_writer.hpp"

#include <fcntl.h>
#include <lz4frame.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "shared/mcap/mcap_format.hpp"

namespace sai::mcap {

using namespace format;

std::string_view compression_name(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    case Compression::kNone:
      break;
  }
  return "";
}

Result<Compression> parse_compression(std::string_view name) {
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  if (name.empty() || name == "none") return Compression::kNone;
  return make_error(ErrorCode::kInvalidArgument,
                    "compression '" + std::string(name) + "' is not zstd, lz4 or none");
}

namespace {

Result<std::string> compress(Compression c, std::string_view in) {
  std::string out;
  if (c == Compression::kZstd) {
    out.resize(ZSTD_compressBound(in.size()));
    const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
    if (ZSTD_isError(n)) {
      return make_error(ErrorCode::kInternal,
                        std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
    }
    out.resize(n);
    return out;
  }
  if (c == Compression::kLz4) {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    out.resize(LZ4F_compressFrameBound(in.size(), &prefs));
    const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(n)) {
      return make_error(ErrorCode::kInternal,
                        std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
    }
    out.resize(n);
    return out;
  }
  return std::string(in);
}

}  // namespace

Writer::Writer(Sink sink, WriterOptions options)
    : sink_(std::move(sink)), options_(std::move(options)) {}
Writer::~Writer() = default;

Result<std::unique_ptr<Writer>> Writer::open(Sink sink, WriterOptions options) {
  if (!sink) return make_error(ErrorCode::kInvalidArgument, "mcap writer: no sink");
  if (options.chunk_size == 0) options.chunk_size = 1;
  std::unique_ptr<Writer> w(new Writer(std::move(sink), std::move(options)));
  if (auto r = w->emit(kMagic); !r) return std::unexpected(r.error());
  std::string h;
  put_str(h, w->options_.profile);
  put_str(h, w->options_.library);
  if (auto r = w->emit(record(kHeader, h)); !r) return std::unexpected(r.error());
  return w;
}

Result<void> Writer::emit(std::string_view bytes) {
  if (auto r = sink_(bytes); !r) return r;
  data_crc_ = format::crc32_update(data_crc_, bytes);
  offset_ += bytes.size();
  stats_.bytes = offset_;
  return {};
}

Result<std::uint16_t> Writer::add_schema(std::string_view name, std::string_view encoding,
                                         std::string_view data) {
  if (closed_) return make_error(ErrorCode::kInvalidArgument, "mcap writer: closed");
  if (next_schema_ == 0xFFFF)
    return make_error(ErrorCode::kInvalidArgument, "mcap: too many schemas");
  const std::uint16_t id = next_schema_++;
  std::string c;
  put_u16(c, id);
  put_str(c, name);
  put_str(c, encoding);
  put_str(c, data);
  auto rec = record(kSchema, c);
  if (auto r = emit(rec); !r) return std::unexpected(r.error());
  schema_records_.push_back(std::move(rec));
  return id;
}

Result<std::uint16_t> Writer::add_channel(std::uint16_t schema_id, std::string_view topic,
                                          std::string_view message_encoding,
                                          const std::map<std::string, std::string>& metadata) {
  if (closed_) return make_error(ErrorCode::kInvalidArgument, "mcap writer: closed");
  if (schema_id >= next_schema_) {
    return make_error(ErrorCode::kNotFound, "mcap: channel '" + std::string(topic) +
                                                "': unknown schema id " +
                                                std::to_string(schema_id));
  }
  if (next_channel_ == 0xFFFF)
    return make_error(ErrorCode::kInvalidArgument, "mcap: too many channels");
  const std::uint16_t id = next_channel_++;
  std::string c;
  put_u16(c, id);
  put_u16(c, schema_id);
  put_str(c, topic);
  put_str(c, message_encoding);
  std::string m;
  for (const auto& [k, v] : metadata) {
    put_str(m, k);
    put_str(m, v);
  }
  put_str(c, m);
  auto rec = record(kChannel, c);
  if (auto r = emit(rec); !r) return std::unexpected(r.error());
  channel_records_.push_back(std::move(rec));
  channel_counts_[id] = 0;
  return id;
}

Result<void> Writer::write_message(std::uint16_t channel_id, std::uint32_t sequence,
                                   std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                                   std::string_view data) {
  if (closed_) return make_error(ErrorCode::kInvalidArgument, "mcap writer: closed");
  if (!channel_counts_.contains(channel_id)) {
    return make_error(ErrorCode::kNotFound,
                      "mcap: message on unknown channel id " + std::to_string(channel_id));
  }
  if (chunk_.empty()) {
    chunk_start_ns_ = log_time_ns;
    chunk_end_ns_ = log_time_ns;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  chunk_index_[channel_id].push_back({log_time_ns, chunk_.size()});
  put_u8(chunk_, kMessage);
  put_u64(chunk_, 2 + 4 + 8 + 8 + data.size());
  put_u16(chunk_, channel_id);
  put_u32(chunk_, sequence);
  put_u64(chunk_, log_time_ns);
  put_u64(chunk_, publish_time_ns);
  chunk_.append(data);
  if (stats_.messages == 0 || log_time_ns < stats_.message_start_ns)
    stats_.message_start_ns = log_time_ns;
  stats_.message_end_ns = std::max(stats_.message_end_ns, log_time_ns);
  ++stats_.messages;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) return flush_chunk();
  return {};
}

Result<void> Writer::flush_chunk() {
  if (chunk_.empty()) return {};
  auto packed = compress(options_.compression, chunk_);
  if (!packed) return std::unexpected(packed.error());
  ChunkIndex ci;
  ci.start_ns = chunk_start_ns_;
  ci.end_ns = chunk_end_ns_;
  ci.offset = offset_;
  ci.compressed_size = packed->size();
  ci.uncompressed_size = chunk_.size();
  std::string c;
  put_u64(c, chunk_start_ns_);
  put_u64(c, chunk_end_ns_);
  put_u64(c, chunk_.size());
  put_u32(c, format::crc32_update(0, chunk_));
  put_str(c, compression_name(options_.compression));
  put_u64(c, packed->size());
  c.append(*packed);
  const auto rec = record(kChunk, c);
  ci.length = rec.size();
  if (auto r = emit(rec); !r) return r;
  // One Message Index per channel in the chunk, entries in log-time order.
  const std::uint64_t index_start = offset_;
  for (auto& [ch, entries] : chunk_index_) {
    std::stable_sort(entries.begin(), entries.end(), [](const IndexEntry& a, const IndexEntry& b) {
      return a.log_time_ns < b.log_time_ns;
    });
    std::string m;
    put_u16(m, ch);
    put_u32(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& e : entries) {
      put_u64(m, e.log_time_ns);
      put_u64(m, e.offset);
    }
    ci.message_index_offsets[ch] = offset_;
    if (auto r = emit(record(kMessageIndex, m)); !r) return r;
  }
  ci.message_index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunks;
  chunk_.clear();
  chunk_index_.clear();
  return {};
}

Result<void> Writer::add_attachment(std::string_view name, std::string_view media_type,
                                    std::uint64_t log_time_ns, std::uint64_t create_time_ns,
                                    std::string_view data) {
  if (closed_) return make_error(ErrorCode::kInvalidArgument, "mcap writer: closed");
  std::string c;
  put_u64(c, log_time_ns);
  put_u64(c, create_time_ns);
  put_str(c, name);
  put_str(c, media_type);
  put_u64(c, data.size());
  c.append(data);
  put_u32(c, format::crc32_update(0, c));
  const auto rec = record(kAttachment, c);
  std::string ai;
  put_u64(ai, offset_);
  put_u64(ai, rec.size());
  put_u64(ai, log_time_ns);
  put_u64(ai, create_time_ns);
  put_u64(ai, data.size());
  put_str(ai, name);
  put_str(ai, media_type);
  if (auto r = emit(rec); !r) return r;
  attachment_indexes_.push_back(record(kAttachmentIndex, ai));
  return {};
}

Result<void> Writer::add_metadata(std::string_view name,
                                  const std::map<std::string, std::string>& meta) {
  if (closed_) return make_error(ErrorCode::kInvalidArgument, "mcap writer: closed");
  std::string c;
  put_str(c, name);
  std::string m;
  for (const auto& [k, v] : meta) {
    put_str(m, k);
    put_str(m, v);
  }
  put_str(c, m);
  const auto rec = record(kMetadata, c);
  std::string mi;
  put_u64(mi, offset_);
  put_u64(mi, rec.size());
  put_str(mi, name);
  if (auto r = emit(rec); !r) return r;
  metadata_indexes_.push_back(record(kMetadataIndex, mi));
  return {};
}

Result<void> Writer::close() {
  if (closed_) return {};
  if (auto r = flush_chunk(); !r) return r;
  closed_ = true;
  {
    std::string d;
    put_u32(d, data_crc_);
    if (auto r = emit(record(kDataEnd, d)); !r) return r;
  }
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = 0;
  struct Group {
    Op op;
    std::uint64_t start = 0, length = 0;
  };
  std::vector<Group> groups;
  auto write_group = [&](Op op, const std::vector<std::string>& recs) -> Result<void> {
    if (recs.empty()) return {};
    Group g{op, offset_, 0};
    for (const auto& r : recs) {
      if (auto w = emit(r); !w) return w;
      summary_crc = format::crc32_update(summary_crc, r);
    }
    g.length = offset_ - g.start;
    groups.push_back(g);
    return {};
  };
  if (auto r = write_group(kSchema, schema_records_); !r) return r;
  if (auto r = write_group(kChannel, channel_records_); !r) return r;
  {
    std::string s;
    put_u64(s, stats_.messages);
    put_u16(s, static_cast<std::uint16_t>(schema_records_.size()));
    put_u32(s, static_cast<std::uint32_t>(channel_records_.size()));
    put_u32(s, static_cast<std::uint32_t>(attachment_indexes_.size()));
    put_u32(s, static_cast<std::uint32_t>(metadata_indexes_.size()));
    put_u32(s, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_u64(s, stats_.messages ? stats_.message_start_ns : 0);
    put_u64(s, stats_.messages ? stats_.message_end_ns : 0);
    std::string m;
    for (const auto& [ch, n] : channel_counts_) {
      put_u16(m, ch);
      put_u64(m, n);
    }
    put_str(s, m);
    if (auto r = write_group(kStatistics, {record(kStatistics, s)}); !r) return r;
  }
  std::vector<std::string> cis;
  for (const auto& ci : chunk_indexes_) {
    std::string c;
    put_u64(c, ci.start_ns);
    put_u64(c, ci.end_ns);
    put_u64(c, ci.offset);
    put_u64(c, ci.length);
    std::string m;
    for (const auto& [ch, off] : ci.message_index_offsets) {
      put_u16(m, ch);
      put_u64(m, off);
    }
    put_str(c, m);
    put_u64(c, ci.message_index_length);
    put_str(c, compression_name(options_.compression));
    put_u64(c, ci.compressed_size);
    put_u64(c, ci.uncompressed_size);
    cis.push_back(record(kChunkIndex, c));
  }
  if (auto r = write_group(kChunkIndex, cis); !r) return r;
  if (auto r = write_group(kAttachmentIndex, attachment_indexes_); !r) return r;
  if (auto r = write_group(kMetadataIndex, metadata_indexes_); !r) return r;
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    std::string c;
    put_u8(c, g.op);
    put_u64(c, g.start);
    put_u64(c, g.length);
    const auto rec = record(kSummaryOffset, c);
    if (auto r = emit(rec); !r) return r;
    summary_crc = format::crc32_update(summary_crc, rec);
  }
  std::string f;
  put_u64(f, summary_start);
  put_u64(f, summary_offset_start);
  std::string footer;
  put_u8(footer, kFooter);
  put_u64(footer, 8 + 8 + 4);
  footer += f;
  summary_crc = format::crc32_update(summary_crc, footer);
  put_u32(footer, summary_crc);
  if (auto r = emit(footer); !r) return r;
  return emit(kMagic);
}

Result<Sink> file_sink(const std::filesystem::path& path, bool sync) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    return make_error(e == EEXIST ? ErrorCode::kInvalidArgument : ErrorCode::kIo,
                      path.string() + ": cannot create (" + std::strerror(e) + ")" +
                          (e == EEXIST ? "; a recording is never overwritten: pick a new name"
                                       : "; check that the folder exists and is writable"));
  }
  struct Fd {
    explicit Fd(int f) : fd(f) {}
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() { ::close(fd); }
    int fd;
  };
  auto holder = std::make_shared<Fd>(fd);
  return Sink([holder, path, sync](std::string_view b) -> Result<void> {
    while (!b.empty()) {
      const ssize_t n = ::write(holder->fd, b.data(), b.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int e = n < 0 ? errno : EIO;
        return make_error(ErrorCode::kIo,
                          path.string() + ": write failed (" + std::strerror(e) + ")");
      }
      b.remove_prefix(static_cast<std::size_t>(n));
    }
    if (sync && ::fdatasync(holder->fd) != 0) {
      return make_error(ErrorCode::kIo,
                        path.string() + ": fdatasync failed (" + std::strerror(errno) + ")");
    }
    return {};
  });
}

}  // namespace sai::mcap
