// Recording tools end to end (issue 19 §1): `saictl replay` makes sai-host re-publish a
// recording so that an observer sees it as live telemetry; `saictl record start|stop` against
// sai-host without sai-rt still records the requests; the `sai-record` command line: info
// --json fields, cat, export --csv, clear errors for a missing file / unknown topic / unknown
// option, and recover on a file cut in the middle of a chunk.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "host/record/recorder.hpp"
#include "shared/mcap/mcap_reader.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace record = sai::host::record;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

class Recording : public test::ProcessTest {
 protected:
  Recording() : ProcessTest("sai_recording") {}
  // A recording of `n` robot states, 20 ms apart, whose first joint position is marker + i.
  std::filesystem::path make_recording(const std::string& name, int n, double marker) {
    record::RecorderOptions o;
    o.robot_name = "jaco2";
    o.arms = {"arm"};
    o.chunk_size = 2000;
    record::Recorder rec(o);
    const auto file = dir_ / name;
    EXPECT_TRUE(rec.start(file).has_value());
    for (int i = 0; i < n; ++i) {
      v1::Frame f;
      auto* rs = f.mutable_robot_state();
      rs->set_robot("jaco2");
      auto* a = rs->add_arms();
      a->set_arm("arm");
      a->add_position(marker + i);
      for (int k = 1; k < 7; ++k) a->add_position(0.0);
      EXPECT_TRUE(rec.offer_frame(f, 1'000'000'000LL + i * 20'000'000LL));
    }
    (void)rec.stop();
    return file;
  }
  void start_host() {
    host_.start({kBin + "/host/sai-host", "--robot", kRobot, "--insecure", "--listen", op_ep_,
                 "--rt", rt_ep_, "--duration", "60"},
                dir_ / "host.log");
  }
  std::string saictl(const std::string& args, int* rc) {
    return test::run_cmd(kBin + "/tools/saictl --insecure --connect " + op_ep_ + " " + args, rc);
  }
  std::string sai_record(const std::string& args, int* rc) {
    return test::run_cmd(kBin + "/tools/sai-record " + args, rc);
  }
};

TEST_F(Recording, ReplayIsSeenByAnObserverAsLiveTelemetry) {
  const auto file = make_recording("replay.mcap", 50, 1000.0);
  start_host();
  client::ClientOptions co;
  co.endpoint = op_ep_;
  co.insecure = true;
  co.name = "watcher";
  co.role = v1::ROLE_OBSERVER;
  std::unique_ptr<client::Client> obs;
  for (int i = 0; i < 100 && !obs; ++i) {
    auto c = client::Client::connect(co);
    if (c)
      obs = std::move(*c);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(obs) << "sai-host did not answer";
  int rc = -1;
  const auto out = saictl("replay " + file.string() + " --speed 4", &rc);
  ASSERT_EQ(rc, 0) << out;
  std::vector<double> seen;
  for (int i = 0; i < 200 && seen.size() < 50; ++i) {
    auto f = obs->next_telemetry(100);
    if (f && f->has_robot_state() && f->robot_state().arms_size() == 1 &&
        f->robot_state().arms(0).position(0) >= 1000.0) {
      seen.push_back(f->robot_state().arms(0).position(0));
    }
  }
  ASSERT_EQ(seen.size(), 50u) << "the observer saw " << seen.size() << " of 50 replayed states";
  for (std::size_t i = 0; i < seen.size(); ++i)
    EXPECT_DOUBLE_EQ(seen[i], 1000.0 + static_cast<double>(i));
  // A replay of a file that is not there: a clear error, exit 1.
  const auto bad = saictl("replay " + (dir_ / "none.mcap").string(), &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(bad.find("none.mcap"), std::string::npos) << bad;
}

TEST_F(Recording, RecordStartStopWritesTheRequestsWithTheirRefusals) {
  start_host();
  int rc = -1;
  std::string out;
  for (int i = 0; i < 100; ++i) {
    out = saictl("record start " + (dir_ / "req.mcap").string(), &rc);
    if (rc == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(rc, 0) << out;
  out = saictl("record start " + (dir_ / "other.mcap").string(), &rc);
  EXPECT_EQ(rc, 1) << "a second recording while one runs";
  EXPECT_NE(out.find("already recording"), std::string::npos) << out;
  out = saictl("jog 0,0,0 --duration 0.1", &rc);  // wrong size for a 7-joint arm: refused
  out = saictl("record stop", &rc);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("not recording"), std::string::npos) << out;
  std::vector<v1::RequestRecord> refused;
  auto r = mcap::scan(dir_ / "req.mcap", [&](const mcap::MessageView& m) {
    if (m.channel->topic != "/sai/requests") return;
    v1::RequestRecord rr;
    ASSERT_TRUE(rr.ParseFromArray(m.data.data(), static_cast<int>(m.data.size())));
    if (!rr.accepted()) refused.push_back(rr);
  });
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->complete) << r->stop_reason;
  ASSERT_FALSE(refused.empty()) << "the refused jog is in the recording";
  bool jog_refusal = false;
  for (const auto& rr : refused) {
    jog_refusal = jog_refusal ||
                  (rr.request().has_jog() && rr.refusal().find("OUT_OF_RANGE") == 0) ||
                  rr.request().has_record_control();
  }
  EXPECT_TRUE(jog_refusal) << refused[0].DebugString();
}

TEST_F(Recording, SaiRecordInfoCatExportAndRecover) {
  const auto file = make_recording("tool.mcap", 200, 5.0);
  int rc = -1;
  auto out = sai_record("info --json " + file.string(), &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["message_count"].get<int>(), 201);  // + the closing /sai/record_status
  EXPECT_GE(j["chunks"].get<int>(), 2);
  EXPECT_EQ(j["start_ns"].get<std::uint64_t>(), 1'000'000'000u);
  EXPECT_TRUE(j["complete"].get<bool>());
  bool found = false;
  for (const auto& c : j["channels"]) {
    if (c["topic"] == "/sai/robot_state") {
      found = true;
      EXPECT_EQ(c["schema"], "sai.v1.RobotState");
      EXPECT_EQ(c["encoding"], "protobuf");
      EXPECT_EQ(c["message_count"].get<int>(), 200);
    }
  }
  EXPECT_TRUE(found) << out;

  out = sai_record("cat " + file.string() + " --topic /sai/robot_state --limit 2", &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto line = nlohmann::json::parse(out.substr(0, out.find('\n')));
  EXPECT_EQ(line["message"]["arms"][0]["position"][0].get<double>(), 5.0);

  const auto csv = dir_ / "rs.csv";
  out = sai_record("export " + file.string() + " --topic /sai/robot_state --csv " + csv.string(),
                   &rc);
  ASSERT_EQ(rc, 0) << out;
  std::ifstream in(csv);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_EQ(header.rfind("log_time_ns,publish_time_ns,", 0), 0u) << header;
  EXPECT_NE(header.find("arms[0].position[6]"), std::string::npos) << header;
  EXPECT_EQ(row.rfind("1000000000,", 0), 0u) << row;

  out = sai_record("export " + file.string() + " --topic /nope --csv -", &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("/sai/robot_state"), std::string::npos) << "lists the topics it has: " << out;
  out = sai_record("info " + (dir_ / "missing.mcap").string(), &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("missing.mcap"), std::string::npos) << out;
  out = sai_record("info --bogus " + file.string(), &rc);
  EXPECT_NE(rc, 0) << "unknown options are errors";

  // Cut in the middle of the file (inside a chunk): info says incomplete (exit 3), recover
  // writes a complete file with every message of the whole chunks before the cut.
  std::ifstream b(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  // The first cut point inside a chunk (not on a record boundary) after some whole chunks.
  std::size_t at = 0;
  for (std::size_t c = bytes.size() / 10; c < bytes.size() && at == 0; c += 7) {
    auto s = mcap::scan_bytes(std::string_view(bytes).substr(0, c), "cut");
    if (s && s->messages > 0 && s->messages < 200 && s->valid_bytes < c) at = c;
  }
  ASSERT_GT(at, 0u);
  const auto cut = dir_ / "cut.mcap";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, at);
  out = sai_record("info --json " + cut.string(), &rc);
  EXPECT_EQ(rc, 3) << out;
  const auto cj = nlohmann::json::parse(out);
  EXPECT_FALSE(cj["complete"].get<bool>());
  const int readable = cj["message_count"].get<int>();
  EXPECT_GT(readable, 0);
  EXPECT_LT(readable, 200);
  out = sai_record("recover " + cut.string() + " -o " + (dir_ / "fixed.mcap").string(), &rc);
  ASSERT_EQ(rc, 0) << out;
  auto fixed = mcap::scan(dir_ / "fixed.mcap");
  ASSERT_TRUE(fixed.has_value());
  EXPECT_TRUE(fixed->complete) << fixed->stop_reason;
  EXPECT_TRUE(fixed->has_summary);
  EXPECT_EQ(fixed->messages, static_cast<std::uint64_t>(readable));
}

}  // namespace
