#include "shared/mcap/mcap_reader.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "shared/mcap/mcap_format.hpp"

namespace sai::mcap {

using namespace format;

namespace {

// Bounds-checked cursor over one record's content.
class Cursor {
 public:
  Cursor(std::string_view b) : b_(b) {}
  bool ok() const { return ok_; }
  std::size_t left() const { return b_.size() - p_; }
  template <class T>
  T num() {
    if (!ok_ || left() < sizeof(T)) {
      ok_ = false;
      return 0;
    }
    const T v = get_le<T>(b_.data() + p_);
    p_ += sizeof(T);
    return v;
  }
  std::string_view bytes(std::uint64_t n) {
    if (!ok_ || left() < n) {
      ok_ = false;
      return {};
    }
    const auto v = b_.substr(p_, n);
    p_ += n;
    return v;
  }
  std::string_view str() { return bytes(num<std::uint32_t>()); }
  std::map<std::string, std::string> string_map() {
    std::map<std::string, std::string> m;
    Cursor c(bytes(num<std::uint32_t>()));
    while (ok_ && c.ok() && c.left() > 0) {
      std::string k(c.str());
      std::string v(c.str());
      if (c.ok()) m[k] = v;
    }
    if (!c.ok()) ok_ = false;
    return m;
  }
  std::string_view rest() { return bytes(left()); }

 private:
  std::string_view b_;
  std::size_t p_ = 0;
  bool ok_ = true;
};

std::uint32_t crc32_of(std::string_view b) { return format::crc32_update(0, b); }

Result<std::string> decompress(std::string_view compression, std::string_view in,
                               std::uint64_t size) {
  if (size > (std::uint64_t{1} << 30)) {
    return make_error(ErrorCode::kParse, "chunk uncompressed_size " + std::to_string(size) +
                                             " is implausible (> 1 GiB)");
  }
  // The compressed frame's own content size, when it states one, must agree before anything is
  // allocated (a damaged size field must not cost gigabytes).
  if (compression == "zstd") {
    const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
    if (declared == ZSTD_CONTENTSIZE_ERROR) {
      return make_error(ErrorCode::kParse, "zstd: not a zstd frame");
    }
    if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != size) {
      return make_error(ErrorCode::kParse, "zstd frame holds " + std::to_string(declared) +
                                               " bytes, uncompressed_size says " +
                                               std::to_string(size));
    }
  }
  if (compression.empty()) {
    if (in.size() != size) {
      return make_error(ErrorCode::kParse, "uncompressed chunk holds " + std::to_string(in.size()) +
                                               " bytes, uncompressed_size says " +
                                               std::to_string(size));
    }
    return std::string(in);
  }
  std::string out(size, '\0');
  if (compression == "zstd") {
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(n)) {
      return make_error(ErrorCode::kParse, std::string("zstd: ") + ZSTD_getErrorName(n));
    }
    if (n != size) {
      return make_error(ErrorCode::kParse, "zstd chunk decompressed to " + std::to_string(n) +
                                               " bytes, uncompressed_size says " +
                                               std::to_string(size));
    }
    return out;
  }
  if (compression == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
      return make_error(ErrorCode::kInternal, "lz4: cannot create a decompression context");
    }
    std::size_t src_done = 0, dst_done = 0;
    std::size_t ret = 1;
    while (ret != 0 && src_done < in.size()) {
      std::size_t dst = out.size() - dst_done, src = in.size() - src_done;
      ret = LZ4F_decompress(ctx, out.data() + dst_done, &dst, in.data() + src_done, &src, nullptr);
      if (LZ4F_isError(ret)) {
        LZ4F_freeDecompressionContext(ctx);
        return make_error(ErrorCode::kParse, std::string("lz4: ") + LZ4F_getErrorName(ret));
      }
      src_done += src;
      dst_done += dst;
      if (src == 0 && dst == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (ret != 0 || dst_done != size) {
      return make_error(ErrorCode::kParse, "lz4 chunk decompressed to " + std::to_string(dst_done) +
                                               " bytes, uncompressed_size says " +
                                               std::to_string(size));
    }
    return out;
  }
  return make_error(ErrorCode::kUnsupported, "chunk compression '" + std::string(compression) +
                                                 "' is not supported (zstd, lz4 or none)");
}

struct Pass {
  const std::string& name;
  const MessageCallback& cb;
  ScanResult r;
  std::uint64_t summary_messages = 0;
  bool summary_stats = false;
  std::map<std::uint16_t, std::uint64_t> summary_counts;

  std::string where(std::uint64_t off) const {
    return name + " at byte " + std::to_string(off) + ": ";
  }
  // Schema / Channel / Message records, in the data section or inside a chunk. False: malformed.
  bool inner(std::uint8_t op, std::string_view content, std::string& why) {
    Cursor c(content);
    if (op == kSchema) {
      SchemaInfo s;
      s.id = c.num<std::uint16_t>();
      s.name = c.str();
      s.encoding = c.str();
      s.data = c.str();
      if (!c.ok() || s.id == 0) {
        why = "malformed Schema record";
        return false;
      }
      r.schemas.try_emplace(s.id, std::move(s));
      return true;
    }
    if (op == kChannel) {
      ChannelInfo ch;
      ch.id = c.num<std::uint16_t>();
      ch.schema_id = c.num<std::uint16_t>();
      ch.topic = c.str();
      ch.message_encoding = c.str();
      ch.metadata = c.string_map();
      if (!c.ok()) {
        why = "malformed Channel record";
        return false;
      }
      r.channels.try_emplace(ch.id, std::move(ch));
      return true;
    }
    if (op == kMessage) {
      MessageView m;
      const auto ch = c.num<std::uint16_t>();
      m.sequence = c.num<std::uint32_t>();
      m.log_time_ns = c.num<std::uint64_t>();
      m.publish_time_ns = c.num<std::uint64_t>();
      m.data = c.rest();
      if (!c.ok()) {
        why = "malformed Message record";
        return false;
      }
      const auto it = r.channels.find(ch);
      if (it == r.channels.end()) {
        why = "Message on channel id " + std::to_string(ch) + " before its Channel record";
        return false;
      }
      m.channel = &it->second;
      const auto s = r.schemas.find(it->second.schema_id);
      m.schema = s != r.schemas.end() ? &s->second : nullptr;
      if (r.messages == 0 || m.log_time_ns < r.start_ns) r.start_ns = m.log_time_ns;
      r.end_ns = std::max(r.end_ns, m.log_time_ns);
      ++r.messages;
      ++r.message_counts[ch];
      if (cb) cb(m);
      return true;
    }
    return true;  // other records inside a chunk are ignored, as the spec allows
  }
};

}  // namespace

Result<ScanResult> scan(const std::filesystem::path& path, const MessageCallback& on_message) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(ErrorCode::kNotFound, path.string() + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return make_error(ErrorCode::kIo, path.string() + ": read failed");
  const std::string bytes = std::move(ss).str();
  return scan_bytes(bytes, path.string(), on_message);
}

Result<ScanResult> scan_bytes(std::string_view b, const std::string& name,
                              const MessageCallback& on_message) {
  Pass p{name, on_message, {}, 0, false, {}};
  auto& r = p.r;
  r.file_size = b.size();
  if (b.size() < kMagic.size() || b.substr(0, kMagic.size()) != kMagic) {
    return make_error(ErrorCode::kParse, name + ": not an MCAP file (no magic \\x89MCAP0\\r\\n)");
  }
  std::uint64_t off = kMagic.size();
  r.valid_bytes = off;
  bool header = false, in_summary = false;
  std::uint64_t summary_start = 0;
  auto stop = [&](const std::string& why) { r.stop_reason = p.where(off) + why; };
  while (true) {
    if (off == b.size()) {
      stop("the file ends without a Footer (cut short: run `sai-record recover`)");
      break;
    }
    if (b.size() - off < 9) {
      stop("truncated record header");
      break;
    }
    const auto op = static_cast<std::uint8_t>(b[off]);
    const auto len = get_le<std::uint64_t>(b.data() + off + 1);
    if (len > b.size() - off - 9) {
      stop("record (opcode " + std::to_string(op) + ") of " + std::to_string(len) +
           " bytes runs past the end of the file (cut short)");
      break;
    }
    const std::string_view content = b.substr(off + 9, len);
    const std::uint64_t next = off + 9 + len;
    Cursor c(content);
    std::string why;
    if (!header) {
      if (op != kHeader) {
        stop("the first record is not a Header");
        break;
      }
      r.profile = c.str();
      r.library = c.str();
      if (!c.ok()) {
        stop("malformed Header");
        break;
      }
      header = true;
    } else if (op == kSchema || op == kChannel || op == kMessage) {
      if (in_summary && op == kMessage) {
        stop("Message record in the summary section");
        break;
      }
      if (!p.inner(op, content, why)) {
        stop(why);
        break;
      }
    } else if (op == kChunk) {
      if (in_summary) {
        stop("Chunk in the summary section");
        break;
      }
      c.num<std::uint64_t>();
      c.num<std::uint64_t>();
      const auto usize = c.num<std::uint64_t>();
      const auto ucrc = c.num<std::uint32_t>();
      const std::string comp(c.str());
      const auto records = c.bytes(c.num<std::uint64_t>());
      if (!c.ok()) {
        stop("malformed Chunk record");
        break;
      }
      auto raw = decompress(comp, records, usize);
      if (!raw) {
        if (raw.error().code == ErrorCode::kUnsupported) {
          return make_error(ErrorCode::kUnsupported, p.where(off) + raw.error().message);
        }
        stop("chunk: " + raw.error().message);
        break;
      }
      if (ucrc != 0 && crc32_of(*raw) != ucrc) {
        stop("chunk CRC mismatch (damaged chunk)");
        break;
      }
      // The records inside (their CRC checked out): a malformed one ends the pass there.
      std::uint64_t q = 0;
      bool bad = false;
      while (q < raw->size()) {
        if (raw->size() - q < 9) {
          bad = true;
          why = "truncated record inside a chunk";
          break;
        }
        const auto iop = static_cast<std::uint8_t>((*raw)[q]);
        const auto ilen = get_le<std::uint64_t>(raw->data() + q + 1);
        if (ilen > raw->size() - q - 9) {
          bad = true;
          why = "record inside a chunk runs past the chunk";
          break;
        }
        if (!p.inner(iop, std::string_view(*raw).substr(q + 9, ilen), why)) {
          bad = true;
          break;
        }
        q += 9 + ilen;
      }
      if (bad) {
        stop(why);
        break;
      }
      if (r.chunks == 0) r.compression = comp;
      ++r.chunks;
    } else if (op == kAttachment) {
      AttachmentInfo a;
      a.log_time_ns = c.num<std::uint64_t>();
      a.create_time_ns = c.num<std::uint64_t>();
      a.name = c.str();
      a.media_type = c.str();
      a.data = c.bytes(c.num<std::uint64_t>());
      const std::size_t crc_len = len - c.left();
      const auto crc = c.num<std::uint32_t>();
      if (!c.ok()) {
        stop("malformed Attachment record");
        break;
      }
      if (crc != 0 && crc32_of(content.substr(0, crc_len)) != crc) {
        stop("attachment '" + a.name + "': CRC mismatch");
        break;
      }
      r.attachments.push_back(std::move(a));
    } else if (op == kMetadata) {
      std::string mname(c.str());
      auto m = c.string_map();
      if (!c.ok()) {
        stop("malformed Metadata record");
        break;
      }
      r.metadata.emplace_back(std::move(mname), std::move(m));
    } else if (op == kDataEnd) {
      const auto crc = c.num<std::uint32_t>();
      if (!c.ok()) {
        stop("malformed Data End record");
        break;
      }
      if (crc != 0 && crc32_of(b.substr(0, off)) != crc) {
        stop("data section CRC mismatch (Data End)");
        break;
      }
      r.has_data_end = true;
      in_summary = true;
      summary_start = next;
    } else if (op == kStatistics) {
      p.summary_messages = c.num<std::uint64_t>();
      c.num<std::uint16_t>();
      c.num<std::uint32_t>();
      c.num<std::uint32_t>();
      c.num<std::uint32_t>();
      c.num<std::uint32_t>();
      c.num<std::uint64_t>();
      c.num<std::uint64_t>();
      Cursor m(c.bytes(c.num<std::uint32_t>()));
      while (m.ok() && m.left() > 0) {
        const auto ch = m.num<std::uint16_t>();
        const auto n = m.num<std::uint64_t>();
        if (m.ok()) p.summary_counts[ch] = n;
      }
      if (!c.ok() || !m.ok()) {
        stop("malformed Statistics record");
        break;
      }
      p.summary_stats = true;
    } else if (op == kFooter) {
      const auto s_start = c.num<std::uint64_t>();
      c.num<std::uint64_t>();
      const auto crc = c.num<std::uint32_t>();
      if (!c.ok()) {
        stop("malformed Footer");
        break;
      }
      if (b.size() - next != kMagic.size() || b.substr(next) != kMagic) {
        off = next;
        stop("no closing magic after the Footer");
        break;
      }
      if (s_start != 0) {
        if (s_start != summary_start || !in_summary) {
          stop("Footer.summary_start " + std::to_string(s_start) +
               " does not point after the Data End record (" + std::to_string(summary_start) + ")");
          break;
        }
        if (crc != 0 && crc32_of(b.substr(s_start, off + 9 + 16 - s_start)) != crc) {
          stop("summary CRC mismatch (Footer)");
          break;
        }
        if (p.summary_stats &&
            (p.summary_messages != r.messages || p.summary_counts != r.message_counts)) {
          stop("summary Statistics say " + std::to_string(p.summary_messages) +
               " messages, the data section holds " + std::to_string(r.messages));
          break;
        }
        r.has_summary = true;
      }
      r.complete = true;
      r.valid_bytes = b.size();
      break;
    }
    // Message Index, Chunk Index, Attachment / Metadata Index, Summary Offset: positions only,
    // checked by the official reader in the tests.
    off = next;
    r.valid_bytes = off;
  }
  if (!r.complete && r.stop_reason.empty()) r.stop_reason = p.where(off) + "incomplete";
  return r;
}

}  // namespace sai::mcap
