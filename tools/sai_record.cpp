// sai-record: MCAP recordings of sai-host for users without Foxglove (issue 19 §1,
// docs/recording.md): `info` (channels, counts, time range, chunks; --json), `cat` (messages as
// JSON lines, decoded with the schemas stored in the file), `export --csv` (one topic as a CSV
// of its flattened fields) and `recover` (rewrites a file cut short, e.g. by a killed sai-host,
// with its summary and index, from everything up to its last complete chunk).
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/util/json_util.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "shared/io/atomic_file.hpp"
#include "shared/mcap/mcap_reader.hpp"
#include "shared/mcap/mcap_writer.hpp"

namespace {

using nlohmann::json;
namespace pb = google::protobuf;

int fail(const std::string& msg) {
  std::cerr << "sai-record: " << msg << "\n";
  return 1;
}

// Protobuf decoding with the schemas stored in the file (FileDescriptorSet per schema).
class Decoder {
 public:
  // JSON of one message, or an error text.
  sai::Result<json> decode(const sai::mcap::MessageView& m) {
    if (m.schema == nullptr || m.schema->encoding != "protobuf" ||
        m.channel->message_encoding != "protobuf") {
      return sai::make_error(sai::ErrorCode::kUnsupported,
                             "channel " + m.channel->topic + ": encoding '" +
                                 m.channel->message_encoding + "' is not protobuf");
    }
    auto& e = entries_[m.schema->id];
    if (!e.prototype) {
      pb::FileDescriptorSet set;
      if (!set.ParseFromString(m.schema->data)) {
        return sai::make_error(sai::ErrorCode::kParse,
                               "schema '" + m.schema->name + "': data is not a FileDescriptorSet");
      }
      e.pool = std::make_unique<pb::DescriptorPool>();
      for (const auto& f : set.file()) {
        if (e.pool->BuildFile(f) == nullptr) {
          return sai::make_error(sai::ErrorCode::kParse, "schema '" + m.schema->name + "': file " +
                                                             f.name() + " does not build");
        }
      }
      const auto* d = e.pool->FindMessageTypeByName(m.schema->name);
      if (d == nullptr) {
        return sai::make_error(sai::ErrorCode::kNotFound,
                               "schema '" + m.schema->name + "': no such message in its data");
      }
      e.factory = std::make_unique<pb::DynamicMessageFactory>(e.pool.get());
      e.prototype = e.factory->GetPrototype(d);
    }
    std::unique_ptr<pb::Message> msg(e.prototype->New());
    if (!msg->ParseFromArray(m.data.data(), static_cast<int>(m.data.size()))) {
      return sai::make_error(sai::ErrorCode::kParse, "channel " + m.channel->topic + ": message " +
                                                         std::to_string(m.sequence) +
                                                         " does not parse as " + m.schema->name);
    }
    std::string out;
    pb::util::JsonPrintOptions o;
    o.preserve_proto_field_names = true;
    o.always_print_primitive_fields = primitive_fields_;
    if (!pb::util::MessageToJsonString(*msg, &out, o).ok()) {
      return sai::make_error(sai::ErrorCode::kInternal, "JSON conversion failed");
    }
    return json::parse(out);
  }
  void print_defaults(bool on) { primitive_fields_ = on; }

 private:
  struct Entry {
    std::unique_ptr<pb::DescriptorPool> pool;
    std::unique_ptr<pb::DynamicMessageFactory> factory;
    const pb::Message* prototype = nullptr;
  };
  std::map<std::uint16_t, Entry> entries_;
  bool primitive_fields_ = false;
};

json info_json(const sai::mcap::ScanResult& r) {
  json j;
  json chans = json::array();
  for (const auto& [id, c] : r.channels) {
    const auto s = r.schemas.find(c.schema_id);
    const auto n = r.message_counts.find(id);
    chans.push_back({{"topic", c.topic},
                     {"schema", s != r.schemas.end() ? s->second.name : ""},
                     {"encoding", c.message_encoding},
                     {"message_count", n != r.message_counts.end() ? n->second : 0}});
  }
  j["channels"] = chans;
  j["message_count"] = r.messages;
  j["start_ns"] = r.start_ns;
  j["end_ns"] = r.end_ns;
  j["chunks"] = r.chunks;
  j["compression"] = r.compression;
  j["attachments"] = json::array();
  for (const auto& a : r.attachments) {
    j["attachments"].push_back(
        {{"name", a.name}, {"media_type", a.media_type}, {"bytes", a.data.size()}});
  }
  j["metadata"] = json::object();
  for (const auto& [name, m] : r.metadata) j["metadata"][name] = m;
  j["complete"] = r.complete;
  j["summary"] = r.has_summary;
  j["bytes"] = r.file_size;
  if (!r.complete) {
    j["readable_bytes"] = r.valid_bytes;
    j["problem"] = r.stop_reason;
  }
  return j;
}

int cmd_info(const std::string& file, bool as_json) {
  auto r = sai::mcap::scan(file);
  if (!r) return fail(r.error().message);
  if (as_json) {
    std::cout << info_json(*r).dump(2) << "\n";
    return r->complete ? 0 : 3;
  }
  std::printf("file:        %s (%llu bytes)\n", file.c_str(),
              static_cast<unsigned long long>(r->file_size));
  std::printf("library:     %s\n", r->library.c_str());
  std::printf("messages:    %llu in %llu chunks (%s)\n",
              static_cast<unsigned long long>(r->messages),
              static_cast<unsigned long long>(r->chunks),
              r->compression.empty() ? "uncompressed" : r->compression.c_str());
  std::printf("time:        %llu .. %llu ns (%.3f s)\n",
              static_cast<unsigned long long>(r->start_ns),
              static_cast<unsigned long long>(r->end_ns),
              static_cast<double>(r->end_ns - r->start_ns) * 1e-9);
  std::printf("channels:\n");
  for (const auto& [id, c] : r->channels) {
    const auto s = r->schemas.find(c.schema_id);
    const auto n = r->message_counts.find(id);
    std::printf("  %-28s %8llu msgs  %s (%s)\n", c.topic.c_str(),
                static_cast<unsigned long long>(n != r->message_counts.end() ? n->second : 0),
                s != r->schemas.end() ? s->second.name.c_str() : "-", c.message_encoding.c_str());
  }
  for (const auto& a : r->attachments) {
    std::printf("attachment:  %s (%s, %zu bytes)\n", a.name.c_str(), a.media_type.c_str(),
                a.data.size());
  }
  if (r->complete) {
    std::printf("complete:    yes (summary, indexes and CRCs check out)\n");
    return 0;
  }
  std::printf("complete:    NO: %s; %llu of %llu bytes readable (sai-record recover %s)\n",
              r->stop_reason.c_str(), static_cast<unsigned long long>(r->valid_bytes),
              static_cast<unsigned long long>(r->file_size), file.c_str());
  return 3;
}

int cmd_cat(const std::string& file, const std::vector<std::string>& topics, std::uint64_t limit) {
  Decoder dec;
  std::uint64_t n = 0;
  std::string error;
  auto r = sai::mcap::scan(file, [&](const sai::mcap::MessageView& m) {
    if (!error.empty() || (limit > 0 && n >= limit)) return;
    if (!topics.empty() &&
        std::find(topics.begin(), topics.end(), m.channel->topic) == topics.end())
      return;
    auto j = dec.decode(m);
    if (!j) {
      error = j.error().message;
      return;
    }
    json line{{"topic", m.channel->topic},
              {"sequence", m.sequence},
              {"log_time_ns", m.log_time_ns},
              {"publish_time_ns", m.publish_time_ns},
              {"message", std::move(*j)}};
    std::cout << line.dump() << "\n";
    ++n;
  });
  if (!r) return fail(r.error().message);
  if (!error.empty()) return fail(file + ": " + error);
  if (!r->complete) std::cerr << "sai-record: warning: " << r->stop_reason << "\n";
  return 0;
}

void flatten(const json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) flatten(v, prefix.empty() ? k : prefix + "." + k, out);
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i)
      flatten(j[i], prefix + "[" + std::to_string(i) + "]", out);
  } else if (j.is_string()) {
    out.emplace_back(prefix, j.get<std::string>());
  } else {
    out.emplace_back(prefix, j.dump());
  }
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

int cmd_export(const std::string& file, const std::string& topic, const std::string& out_csv) {
  Decoder dec;
  dec.print_defaults(true);  // every field in every row, zeros included
  std::vector<std::string> columns;
  std::map<std::string, std::size_t> column_of;
  std::vector<std::vector<std::pair<std::size_t, std::string>>> rows;
  std::string error;
  bool topic_seen = false;
  auto r = sai::mcap::scan(file, [&](const sai::mcap::MessageView& m) {
    if (!error.empty() || m.channel->topic != topic) return;
    topic_seen = true;
    auto j = dec.decode(m);
    if (!j) {
      error = j.error().message;
      return;
    }
    std::vector<std::pair<std::string, std::string>> cells;
    cells.emplace_back("log_time_ns", std::to_string(m.log_time_ns));
    cells.emplace_back("publish_time_ns", std::to_string(m.publish_time_ns));
    flatten(*j, "", cells);
    auto& row = rows.emplace_back();
    for (auto& [k, v] : cells) {
      auto it = column_of.find(k);
      if (it == column_of.end()) {
        it = column_of.emplace(k, columns.size()).first;
        columns.push_back(k);
      }
      row.emplace_back(it->second, std::move(v));
    }
  });
  if (!r) return fail(r.error().message);
  if (!error.empty()) return fail(file + ": " + error);
  if (!topic_seen) {
    std::string known;
    for (const auto& [id, c] : r->channels) known += (known.empty() ? "" : ", ") + c.topic;
    return fail(file + ": no messages on topic '" + topic + "'; it has: " + known);
  }
  std::string text;
  for (std::size_t i = 0; i < columns.size(); ++i) text += (i ? "," : "") + csv_cell(columns[i]);
  text += "\n";
  for (const auto& row : rows) {
    std::vector<std::string> cells(columns.size());
    for (const auto& [c, v] : row) cells[c] = v;
    for (std::size_t i = 0; i < cells.size(); ++i) text += (i ? "," : "") + csv_cell(cells[i]);
    text += "\n";
  }
  if (out_csv == "-") {
    std::cout << text;
  } else if (auto w = sai::io::write_file_atomic(out_csv, text); !w) {
    return fail(w.error().message);
  } else {
    std::fprintf(stderr, "sai-record: wrote %zu rows x %zu columns of %s to %s\n", rows.size(),
                 columns.size(), topic.c_str(), out_csv.c_str());
  }
  if (!r->complete) std::cerr << "sai-record: warning: " << r->stop_reason << "\n";
  return 0;
}

int cmd_recover(const std::string& file, std::string out) {
  struct Msg {
    std::uint16_t channel;
    std::uint32_t sequence;
    std::uint64_t log, publish;
    std::string data;
  };
  std::vector<Msg> msgs;
  auto r = sai::mcap::scan(file, [&](const sai::mcap::MessageView& m) {
    msgs.push_back(
        {m.channel->id, m.sequence, m.log_time_ns, m.publish_time_ns, std::string(m.data)});
  });
  if (!r) return fail(r.error().message);
  if (out.empty()) out = file;
  auto af = sai::io::AtomicFile::create(out);
  if (!af) return fail(af.error().message);
  sai::mcap::WriterOptions wo;
  auto comp = sai::mcap::parse_compression(r->compression);
  wo.compression = comp ? *comp : sai::mcap::Compression::kZstd;
  wo.profile = r->profile;
  wo.library = r->library.empty() ? "sai-record recover" : r->library;
  auto* afp = &*af;
  auto w = sai::mcap::Writer::open([afp](std::string_view b) { return afp->write(b); }, wo);
  if (!w) return fail(w.error().message);
  std::map<std::uint16_t, std::uint16_t> schema_map, channel_map;
  for (const auto& [id, s] : r->schemas) {
    auto n = (*w)->add_schema(s.name, s.encoding, s.data);
    if (!n) return fail(n.error().message);
    schema_map[id] = *n;
  }
  for (const auto& [id, c] : r->channels) {
    const auto sm = schema_map.find(c.schema_id);
    auto n = (*w)->add_channel(sm != schema_map.end() ? sm->second : 0, c.topic, c.message_encoding,
                               c.metadata);
    if (!n) return fail(n.error().message);
    channel_map[id] = *n;
  }
  for (const auto& [name, m] : r->metadata) {
    if (auto x = (*w)->add_metadata(name, m); !x) return fail(x.error().message);
  }
  for (const auto& a : r->attachments) {
    if (auto x =
            (*w)->add_attachment(a.name, a.media_type, a.log_time_ns, a.create_time_ns, a.data);
        !x) {
      return fail(x.error().message);
    }
  }
  for (const auto& m : msgs) {
    if (auto x = (*w)->write_message(channel_map[m.channel], m.sequence, m.log, m.publish, m.data);
        !x) {
      return fail(x.error().message);
    }
  }
  if (auto x = (*w)->close(); !x) return fail(x.error().message);
  if (auto x = af->commit(); !x) return fail(x.error().message);
  std::printf("recovered %llu messages in %llu chunks of %s into %s%s%s\n",
              static_cast<unsigned long long>(msgs.size()),
              static_cast<unsigned long long>((*w)->stats().chunks), file.c_str(), out.c_str(),
              r->complete ? " (the file was complete already)" : "; dropped after the damage: ",
              r->complete ? "" : r->stop_reason.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sai-record: inspect, print, export and repair sai-host's MCAP recordings"};
  app.require_subcommand(1);
  std::string file, topic, csv, out;
  std::vector<std::string> topics;
  bool as_json = false;
  std::uint64_t limit = 0;
  auto* info = app.add_subcommand(
      "info",
      "channels, message counts, time range and chunks; exit 3 when the file is incomplete");
  info->add_option("file", file, "the .mcap file")->required();
  info->add_flag("--json", as_json,
                 "one JSON object: channels [{topic, schema, encoding, message_count}], "
                 "message_count, start_ns, end_ns, chunks, ...");
  auto* cat =
      app.add_subcommand("cat", "messages as JSON lines, decoded with the file's own schemas");
  cat->add_option("file", file, "the .mcap file")->required();
  cat->add_option("--topic", topics, "only these topics (repeatable)");
  cat->add_option("--limit", limit, "at most N messages (0 = all)");
  auto* exp = app.add_subcommand(
      "export",
      "one topic as CSV: log_time_ns, publish_time_ns and every field (arrays as name[i])");
  exp->add_option("file", file, "the .mcap file")->required();
  exp->add_option("--topic", topic, "the topic, e.g. /sai/robot_state")->required();
  exp->add_option("--csv", csv, "output CSV file ('-' = stdout)")->required();
  auto* rec =
      app.add_subcommand("recover", "rewrite a recording cut short with its summary and indexes");
  rec->add_option("file", file, "the .mcap file")->required();
  rec->add_option("-o,--output", out, "write here instead of replacing FILE (atomically)");
  CLI11_PARSE(app, argc, argv);
  if (*info) return cmd_info(file, as_json);
  if (*cat) return cmd_cat(file, topics, limit);
  if (*exp) return cmd_export(file, topic, csv);
  return cmd_recover(file, out);
}
