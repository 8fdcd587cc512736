// shared/mcap: what the writer writes the reader reads back (every compression), a file cut at
// any byte is read up to its last complete chunk and never crashes the reader, damage is
// reported with the file and where, and the writer refuses what the format cannot hold.
// (The official reader checks the same files' layout in tests/record.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "shared/mcap/mcap_reader.hpp"
#include "shared/mcap/mcap_writer.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai;

struct Written {
  std::string bytes;
  std::vector<std::string> payloads;        // in write order
  std::vector<std::size_t> chunk_ends;      // file size after each chunk and its message indexes
  std::vector<std::size_t> chunk_messages;  // messages written up to that chunk
};

Written write_sample(mcap::Compression c, int messages, std::size_t chunk_size) {
  Written w;
  mcap::WriterOptions o;
  o.compression = c;
  o.chunk_size = chunk_size;
  auto wr = mcap::Writer::open(
      [&](std::string_view b) -> Result<void> {
        w.bytes.append(b);
        return {};
      },
      o);
  EXPECT_TRUE(wr.has_value());
  auto& writer = **wr;
  auto s = writer.add_schema("test.Msg", "protobuf",
                             std::string("\x0a\x03"
                                         "abc",
                                         5));
  EXPECT_TRUE(s.has_value());
  auto a = writer.add_channel(*s, "/a", "protobuf", {{"k", "v"}});
  auto b = writer.add_channel(*s, "/b", "protobuf");
  EXPECT_TRUE(a && b);
  EXPECT_TRUE(writer.add_metadata("sai", {{"robot", "jaco2"}}).has_value());
  EXPECT_TRUE(
      writer.add_attachment("robot.yaml", "application/yaml", 5, 6, "name: x\n").has_value());
  std::uint64_t chunks = 0;
  for (int i = 0; i < messages; ++i) {
    std::string p =
        "payload-" + std::to_string(i) + std::string(static_cast<std::size_t>(i % 37), 'x');
    EXPECT_TRUE(writer
                    .write_message(i % 3 == 0 ? *b : *a, static_cast<std::uint32_t>(i),
                                   1000 + static_cast<std::uint64_t>(i) * 10, 7, p)
                    .has_value());
    if (writer.stats().chunks != chunks) {
      chunks = writer.stats().chunks;
      w.chunk_ends.push_back(w.bytes.size());
      w.chunk_messages.push_back(static_cast<std::size_t>(i) + 1);
    }
    w.payloads.push_back(std::move(p));
  }
  EXPECT_TRUE(writer.close().has_value());
  return w;
}

class McapRoundTrip : public ::testing::TestWithParam<mcap::Compression> {};

TEST_P(McapRoundTrip, WhatIsWrittenIsReadBackWithSummaryAndCounts) {
  const auto w = write_sample(GetParam(), 500, 2000);
  std::vector<std::string> got;
  std::vector<std::string> topics;
  auto r = mcap::scan_bytes(w.bytes, "mem", [&](const mcap::MessageView& m) {
    got.emplace_back(m.data);
    topics.push_back(m.channel->topic);
    ASSERT_NE(m.schema, nullptr);
    EXPECT_EQ(m.schema->name, "test.Msg");
  });
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->complete) << r->stop_reason;
  EXPECT_TRUE(r->has_summary);
  EXPECT_EQ(r->messages, 500u);
  EXPECT_EQ(got, w.payloads);
  EXPECT_EQ(topics[0], "/b");
  EXPECT_EQ(topics[1], "/a");
  EXPECT_GT(r->chunks, 5u);
  EXPECT_EQ(r->start_ns, 1000u);
  EXPECT_EQ(r->end_ns, 1000u + 499 * 10);
  EXPECT_EQ(r->compression, std::string(mcap::compression_name(GetParam())));
  ASSERT_EQ(r->channels.size(), 2u);
  EXPECT_EQ(r->channels.at(0).metadata.at("k"), "v");
  EXPECT_EQ(r->message_counts.at(1), 167u);  // /b: i % 3 == 0
  ASSERT_EQ(r->attachments.size(), 1u);
  EXPECT_EQ(r->attachments[0].data, "name: x\n");
  ASSERT_EQ(r->metadata.size(), 1u);
  EXPECT_EQ(r->metadata[0].second.at("robot"), "jaco2");
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapRoundTrip,
                         ::testing::Values(mcap::Compression::kNone, mcap::Compression::kZstd,
                                           mcap::Compression::kLz4));

TEST(Mcap, AFileCutAtAnyByteIsReadUpToItsLastCompleteChunk) {
  const auto w = write_sample(mcap::Compression::kZstd, 120, 600);
  ASSERT_GE(w.chunk_ends.size(), 3u);
  for (std::size_t cut = 8; cut < w.bytes.size(); ++cut) {
    std::vector<std::string> got;
    auto r = mcap::scan_bytes(std::string_view(w.bytes).substr(0, cut), "cut",
                              [&](const mcap::MessageView& m) { got.emplace_back(m.data); });
    ASSERT_TRUE(r.has_value()) << "cut at " << cut << ": " << r.error().message;
    EXPECT_FALSE(r->complete) << "cut at " << cut;
    EXPECT_FALSE(r->stop_reason.empty());
    EXPECT_LE(r->valid_bytes, cut);
    // Exactly the messages of the chunks that are whole before the cut, in order.
    std::size_t whole = 0, at_least = 0;
    for (std::size_t k = 0; k < w.chunk_ends.size(); ++k) {
      if (w.chunk_ends[k] <= cut) {
        ++whole;
        at_least = w.chunk_messages[k];
      }
    }
    ASSERT_LE(got.size(), w.payloads.size());
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], w.payloads[i]) << "cut " << cut;
    EXPECT_GE(r->chunks, whole) << "cut at " << cut;
    EXPECT_GE(got.size(), at_least) << "cut at " << cut;
    EXPECT_EQ(r->messages, got.size());
  }
}

TEST(Mcap, DamageIsReportedWithTheFileAndTheOffset) {
  const auto w = write_sample(mcap::Compression::kNone, 60, 400);
  // A flipped byte inside the second chunk's records: CRC mismatch there, the first chunk's
  // messages still come through.
  std::string bad = w.bytes;
  bad[w.chunk_ends[0] + 80] ^= 0x5A;
  std::size_t n = 0;
  auto r = mcap::scan_bytes(bad, "damaged.mcap", [&](const mcap::MessageView&) { ++n; });
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->complete);
  EXPECT_NE(r->stop_reason.find("damaged.mcap at byte"), std::string::npos) << r->stop_reason;
  EXPECT_NE(r->stop_reason.find("CRC"), std::string::npos) << r->stop_reason;
  EXPECT_GT(n, 0u);
  EXPECT_LT(n, 60u);

  // A flipped byte in the Header (outside any chunk): the Data End CRC catches it.
  std::string hdr = w.bytes;
  hdr[8 + 9 + 4 + 4] ^= 0x01;  // inside Header.library ("sai")
  auto h = mcap::scan_bytes(hdr, "hdr.mcap");
  ASSERT_TRUE(h.has_value());
  EXPECT_FALSE(h->complete);
  EXPECT_NE(h->stop_reason.find("data section CRC"), std::string::npos) << h->stop_reason;

  auto magic = mcap::scan_bytes("not an mcap file", "x.txt");
  ASSERT_FALSE(magic.has_value());
  EXPECT_NE(magic.error().message.find("x.txt"), std::string::npos);
}

TEST(Mcap, WriterRefusesUnknownIdsAndFileSinkNeverOverwrites) {
  std::string out;
  auto w = mcap::Writer::open([&](std::string_view b) -> Result<void> {
    out.append(b);
    return {};
  });
  ASSERT_TRUE(w.has_value());
  EXPECT_FALSE((*w)->add_channel(9, "/x", "protobuf").has_value());
  EXPECT_FALSE((*w)->write_message(3, 0, 0, 0, "x").has_value());
  EXPECT_FALSE(mcap::parse_compression("gzip").has_value());

  const auto dir =
      std::filesystem::temp_directory_path() / ("sai_mcap_sink_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "a.mcap";
  std::ofstream(file) << "old";
  auto s = mcap::file_sink(file);
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(s.error().message.find("never overwritten"), std::string::npos) << s.error().message;
  auto missing = mcap::scan(dir / "missing.mcap");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("missing.mcap"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
