// sai-skills import-record (host/skill/record_import.hpp, issue 19 §1): demonstrations from
// sai-host's MCAP recordings. The recordings here are made by the recorder itself
// (host/record/recorder.hpp) from synthetic robot states, or by shared/mcap's writer where a
// test needs a broken or foreign file.
#include "host/skill/record_import.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "host/record/recorder.hpp"
#include "host/skill/demo_io.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/mcap/mcap_writer.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::host::skill;
namespace fs = std::filesystem;
namespace v1 = sai::v1;

class ImportRecord : public sai::test::TempDirTest {
 protected:
  ImportRecord() : TempDirTest("import_record") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_);
  }
};

void set_position(v1::Pose* p, const Eigen::Vector3d& x) {
  p->mutable_position()->set_x(x.x());
  p->mutable_position()->set_y(x.y());
  p->mutable_position()->set_z(x.z());
}

// One RobotState of the Movo: the left arm idle, the right arm at `ee` with goal `g`.
v1::RobotState state_at(double t, const Eigen::Vector3d& ee, bool goal, const Eigen::Vector3d& g,
                        bool held) {
  v1::RobotState rs;
  rs.set_robot("movo");
  rs.set_host_link_ok(true);
  auto* left = rs.add_arms();
  left->set_arm("left");
  set_position(left->mutable_ee_pose(), {0.85, 0.49, 0.52});
  left->set_servo_stamp_ns(static_cast<std::uint64_t>(t * 1e9));
  auto* a = rs.add_arms();
  a->set_arm("right");
  a->set_state(held ? v1::SAFETY_HOLD : v1::SAFETY_ENABLED);
  a->set_reason(held ? "user-hold" : "none");
  for (double q : {0.5, 1.77, 0.0, -2.94, 0.0, -3.15, 0.0}) a->add_position(q);
  set_position(a->mutable_ee_pose(), ee);
  a->mutable_ee_pose()->mutable_orientation()->set_w(1.0);
  a->set_servo_stamp_ns(static_cast<std::uint64_t>(t * 1e9));
  set_position(a->mutable_goal(), g);
  a->set_goal_active(goal);
  return rs;
}

// The states of a streamed reach: the right arm's goal holds at `a` for 1 s, moves linearly to
// `b` over 1 s, then holds; the end effector follows with a first-order lag (`lag_s`), standing
// still in [pause_from, pause_to) (a VM stall) while the stamps go on; held from `hold_at`.
// Stamps 4 ms apart, 1001 states.
std::vector<v1::RobotState> reach(bool with_goal = true, double hold_at = 1e9, double lag_s = 0.1,
                                  double pause_from = 1e9, double pause_to = 1e9) {
  const Eigen::Vector3d a(0.75, -0.40, 0.58), b(0.60, -0.20, 0.62);
  Eigen::Vector3d ee = a;
  std::vector<v1::RobotState> out;
  for (int i = 0; i <= 1000; ++i) {
    const double t = 100.0 + i * 0.004;
    const double u = std::clamp((t - 101.0) / 1.0, 0.0, 1.0);
    const Eigen::Vector3d g = a + u * (b - a);
    if (t < pause_from || t >= pause_to) ee += (g - ee) * (0.004 / lag_s);
    out.push_back(state_at(t, ee, with_goal && t > 100.2, g, t >= hold_at));
  }
  return out;
}

// What sai-host records while it relays sai-rt's telemetry: the recorder, offered each state
// (and a TimingStats every 250) as the gateway offers them.
fs::path record(const fs::path& f, const std::vector<v1::RobotState>& states,
                std::size_t chunk_size = 256 * 1024) {
  sai::host::record::RecorderOptions o;
  o.chunk_size = chunk_size;
  sai::host::record::Recorder rec(o);
  EXPECT_TRUE(rec.start(f).has_value());
  std::int64_t log_ns = 1'700'000'000'000'000'000;
  for (std::size_t i = 0; i < states.size(); ++i) {
    v1::Frame fr;
    if (i % 250 == 0) {
      fr.mutable_timing()->set_servo_cycles(1000);
      EXPECT_TRUE(rec.offer_frame(fr, log_ns));
    }
    *fr.mutable_robot_state() = states[i];
    fr.mutable_header()->set_stamp_ns(states[i].arms(1).servo_stamp_ns());
    log_ns += 4'000'000;
    EXPECT_TRUE(rec.offer_frame(fr, log_ns));
  }
  const auto st = rec.stop();
  EXPECT_EQ(st.dropped(), 0u);
  return f;
}

// An MCAP file with one /sai/robot_state channel of schema `schema` and the given payloads.
fs::path write_raw(const fs::path& f, const std::string& schema,
                   const std::vector<std::string>& payloads) {
  std::string bytes;
  auto w = sai::mcap::Writer::open([&](std::string_view s) -> sai::Result<void> {
    bytes.append(s);
    return {};
  });
  EXPECT_TRUE(w.has_value());
  auto sid = (*w)->add_schema(schema, "protobuf", sai::host::record::sai_descriptor_set());
  auto cid = (*w)->add_channel(*sid, "/sai/robot_state", "protobuf");
  std::uint32_t seq = 0;
  for (const auto& p : payloads) {
    ++seq;
    EXPECT_TRUE((*w)->write_message(*cid, seq, 1000 + seq, 1000 + seq, p).has_value());
  }
  EXPECT_TRUE((*w)->close().has_value());
  EXPECT_TRUE(sai::io::write_file_atomic(f, bytes).has_value());
  return f;
}

std::string import_error(const fs::path& f, const ImportOptions& o = ImportOptions{}) {
  auto r = import_record(f, o);
  return r ? std::string() : r.error().message;
}

TEST_F(ImportRecord, TrimsToTheReachAndResamples) {
  const fs::path f = record(dir_ / "rec.mcap", reach());
  ImportOptions o;
  ReadInfo info;
  auto tr = import_record(f, o, &info);
  ASSERT_TRUE(tr) << tr.error().message;
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.states, 1001u);
  ASSERT_EQ(tr->cols(), 3);
  // Starts just before the goal leaves the plateau (t = 101 s) at the start, in cm...
  EXPECT_NEAR((*tr)(0, 0), 75.0, 0.05);
  EXPECT_NEAR((*tr)(0, 1), -40.0, 0.05);
  // ...and ends once the arm has settled (within 1.5 s of the last goal change at 102 s).
  const Eigen::Index n = tr->rows();
  EXPECT_GT(n, 100);
  EXPECT_LE(n, 1 + 250);
  EXPECT_LT((tr->row(n - 1).transpose() - Eigen::Vector3d(60, -20, 62)).norm(), 1.5);
  // dt = 0.01 s: consecutive samples at most v_max * dt apart (v_max ~ 0.25 m/s).
  for (Eigen::Index i = 1; i < n; ++i) EXPECT_LT((tr->row(i) - tr->row(i - 1)).norm(), 0.5);

  o.trim = false;
  auto whole = import_record(f, o);
  ASSERT_TRUE(whole);
  EXPECT_EQ(whole->rows(), 401);  // 4 s at 0.01 s
  o.dt_s = 0.02;
  auto coarse = import_record(f, o);
  ASSERT_TRUE(coarse);
  EXPECT_EQ(coarse->rows(), 201);
}

// A pause short of the goal is not the end of the reach: the arm (lag 0.3 s, ~5 cm behind when
// the goal stops) stands still for 0.1 s right after the last goal change, then arrives.
TEST_F(ImportRecord, APauseShortOfTheGoalDoesNotEndTheReach) {
  const fs::path f = record(dir_ / "rec.mcap", reach(true, 1e9, 0.3, 102.1, 102.2));
  auto tr = import_record(f, ImportOptions{});
  ASSERT_TRUE(tr) << tr.error().message;
  const Eigen::Index n = tr->rows();
  EXPECT_LT((tr->row(n - 1).transpose() - Eigen::Vector3d(60, -20, 62)).norm(), 1.0)
      << "the reach was cut at the pause, " << n << " samples";
  EXPECT_LE(n, 1 + 250);  // still within max_tail_s (1.5 s) of the last goal change
}

TEST_F(ImportRecord, DemosCsvRoundTripsThroughTheReader) {
  const fs::path f = record(dir_ / "rec.mcap", reach());
  auto tr = import_record(f, ImportOptions{});
  ASSERT_TRUE(tr);
  const fs::path csv = dir_ / "cup_a.csv";
  ASSERT_TRUE(write_demos_csv({*tr, *tr}, csv));
  auto demos = load_demos_csv(csv);
  ASSERT_TRUE(demos) << demos.error().message;
  ASSERT_EQ(demos->size(), 2u);
  EXPECT_EQ((*demos)[1].cols(), 3);
  EXPECT_EQ((*demos)[1].rows(), tr->rows());
  EXPECT_LT(((*demos)[1] - *tr).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_FALSE(write_demos_csv({}, csv));
}

// Fields this build does not know (a newer sai-rt; the protocol only adds fields) are ignored,
// known fields keep their meaning.
TEST_F(ImportRecord, FieldsOfANewerProtocolAreIgnored) {
  std::vector<std::string> plain, newer;
  for (const auto& rs : reach()) {
    plain.push_back(rs.SerializeAsString());
    // Field 99 (varint 1), unknown to RobotState here.
    newer.push_back(plain.back() + std::string("\x98\x06\x01", 3));
  }
  const fs::path a = write_raw(dir_ / "plain.mcap", "sai.v1.RobotState", plain);
  const fs::path b = write_raw(dir_ / "newer.mcap", "sai.v1.RobotState", newer);
  auto ta = import_record(a, ImportOptions{});
  auto tb = import_record(b, ImportOptions{});
  ASSERT_TRUE(ta && tb) << (tb ? "" : tb.error().message);
  ASSERT_EQ(ta->rows(), tb->rows());
  EXPECT_EQ((*ta - *tb).cwiseAbs().maxCoeff(), 0.0);
}

// A recorder killed mid-recording leaves the file without its summary: read up to the last
// complete chunk, and say so.
TEST_F(ImportRecord, AFileCutShortIsReadUpToItsLastChunk) {
  const fs::path f = record(dir_ / "rec.mcap", reach(), 16 * 1024);
  std::string bytes;
  {
    std::ifstream is(f, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(is), {});
  }
  ASSERT_GT(bytes.size(), 20000u);
  const fs::path cut = dir_ / "cut.mcap";
  ASSERT_TRUE(sai::io::write_file_atomic(cut, bytes.substr(0, bytes.size() * 3 / 4)));
  ReadInfo info;
  auto s = read_record(cut, "right", &info);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_FALSE(info.complete);
  EXPECT_FALSE(info.stop_reason.empty());
  EXPECT_GT(info.states, 300u);
  EXPECT_LT(info.states, 1001u);
  EXPECT_EQ(s->size(), info.states);
}

TEST_F(ImportRecord, BadInputGivesClearErrors) {
  const auto states = reach();
  const fs::path good = record(dir_ / "good.mcap", states);
  // Not MCAP (e.g. the JSON lines of `saictl record FILE`): the file, and what to record with.
  {
    const fs::path j = dir_ / "old.jsonl";
    std::ofstream(j) << "{\"robotState\":{}}\n";
    const std::string e = import_error(j);
    EXPECT_NE(e.find(j.string()), std::string::npos) << e;
    EXPECT_NE(e.find("saictl record start FILE.mcap"), std::string::npos) << e;
  }
  EXPECT_NE(import_error(dir_ / "missing.mcap").find("cannot open"), std::string::npos);
  // A message that is not a RobotState: the file, the channel and the message.
  {
    std::vector<std::string> p;
    for (int i = 0; i < 5; ++i)
      p.push_back(states[static_cast<std::size_t>(i)].SerializeAsString());
    p[2] = std::string("\xff\xff\xff\xff", 4);
    const std::string e = import_error(write_raw(dir_ / "garbage.mcap", "sai.v1.RobotState", p));
    EXPECT_NE(e.find("garbage.mcap: /sai/robot_state message 3"), std::string::npos) << e;
    EXPECT_NE(e.find("does not parse as sai.v1.RobotState"), std::string::npos) << e;
  }
  // The topic with another schema.
  {
    const std::string e = import_error(
        write_raw(dir_ / "schema.mcap", "sai.v1.TimingStats", {states[0].SerializeAsString()}));
    EXPECT_NE(e.find("want protobuf sai.v1.RobotState"), std::string::npos) << e;
  }
  {
    ImportOptions o;
    o.arm = "middle";
    const std::string e = import_error(good, o);
    EXPECT_NE(e.find("no arm 'middle'"), std::string::npos) << e;
    EXPECT_NE(e.find("left, right"), std::string::npos) << e;
  }
  {
    auto ss = states;
    ss[7].mutable_arms(1)->clear_ee_pose();
    const std::string e = import_error(record(dir_ / "noee.mcap", ss));
    EXPECT_NE(e.find("message 8"), std::string::npos) << e;
    EXPECT_NE(e.find("ee_pose"), std::string::npos) << e;
  }
  {
    auto ss = states;
    ss[9].mutable_arms(1)->mutable_ee_pose()->mutable_position()->set_x(NAN);
    EXPECT_NE(import_error(record(dir_ / "nan.mcap", ss)).find("no finite ee_pose"),
              std::string::npos);
  }
  // Only TimingStats recorded: which channels there are.
  {
    sai::host::record::Recorder rec(sai::host::record::RecorderOptions{});
    ASSERT_TRUE(rec.start(dir_ / "timing.mcap"));
    v1::Frame fr;
    fr.mutable_timing()->set_servo_cycles(1);
    ASSERT_TRUE(rec.offer_frame(fr, 1));
    (void)rec.stop();
    const std::string e = import_error(dir_ / "timing.mcap");
    EXPECT_NE(e.find("no /sai/robot_state messages (channels: "), std::string::npos) << e;
    EXPECT_NE(e.find("/sai/timing"), std::string::npos) << e;
  }
  const fs::path nogoal = record(dir_ / "nogoal.mcap", reach(false));
  EXPECT_NE(import_error(nogoal).find("never had an active goal"), std::string::npos);
  ImportOptions raw;
  raw.trim = false;
  EXPECT_EQ(import_error(nogoal, raw), "");
  // A hold in the middle of the reach (lease expired, host link lost): incomplete.
  {
    const fs::path held = record(dir_ / "held.mcap", reach(true, 101.5));
    const std::string e = import_error(held);
    EXPECT_NE(e.find("SAFETY_HOLD (reason 'user-hold')"), std::string::npos) << e;
    EXPECT_NE(e.find("record it again"), std::string::npos) << e;
    ImportOptions lax;
    lax.require_enabled = false;
    EXPECT_EQ(import_error(held, lax), "");
  }
  // Only the plateau recorded: the reach is missing.
  {
    const std::vector<v1::RobotState> plateau(states.begin(), states.begin() + 240);
    EXPECT_NE(import_error(record(dir_ / "plateau.mcap", plateau)).find("never left"),
              std::string::npos);
  }
}

}  // namespace
