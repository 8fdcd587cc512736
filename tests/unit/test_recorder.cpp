// host/record: the Recorder writes what it is offered into MCAP channels per Frame body, with
// the sai/v1 FileDescriptorSet as schemas, requests with their refusal reasons, the robot model
// attached; a full queue drops and counts (offered = written + dropped, and the file says how
// many were dropped); directory mode rotates by size; bad paths are refused with the path; the
// Replayer hands out the telemetry at the recorded spacing; GatewayCore guards the controls.
#include <google/protobuf/descriptor.pb.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "host/gateway/gateway_core.hpp"
#include "host/record/recorder.hpp"
#include "host/record/replay.hpp"
#include "shared/mcap/mcap_reader.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai;
namespace record = sai::host::record;

class RecorderTest : public test::TempDirTest {
 protected:
  RecorderTest() : TempDirTest("recorder") {}
  void SetUp() override {
    TempDirTest::SetUp();
    std::filesystem::create_directories(dir_);
    opts_.robot_file = SAI_CONFIG_DIR "/robots/jaco2.yaml";
    opts_.robot_name = "jaco2";
    opts_.arms = {"arm"};
  }
  static v1::Frame state(int i) {
    v1::Frame f;
    f.mutable_header()->set_stamp_ns(static_cast<std::uint64_t>(i) + 1);
    auto* rs = f.mutable_robot_state();
    rs->set_robot("jaco2");
    auto* a = rs->add_arms();
    a->set_arm("arm");
    for (int k = 0; k < 7; ++k) a->add_position(0.01 * i + k);
    return f;
  }
  record::RecorderOptions opts_;
};

TEST_F(RecorderTest, TelemetryAndRequestsGoToTheirChannelsWithTheProtoSchemas) {
  record::Recorder rec(opts_);
  const auto file = dir_ / "a.mcap";
  ASSERT_TRUE(rec.start(file).has_value());
  EXPECT_FALSE(rec.start(dir_ / "b.mcap").has_value()) << "a second start while recording";
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(rec.offer_frame(state(i), 1'000'000 + i * 1000));
  v1::Frame t;
  t.mutable_timing()->set_servo_cycles(42);
  ASSERT_TRUE(rec.offer_frame(t, 2'000'000));
  v1::Frame req;
  req.mutable_jog()->set_arm("nope");
  const std::string bytes = proto::encode(req);
  v1::Frame reply;
  *reply.mutable_error() = proto::wire_error(v1::Error::UNKNOWN_ARM, "unknown arm 'nope'");
  ASSERT_TRUE(rec.offer_request("\x01\x02", "op", bytes.data(), bytes.size(), reply, 3'000'000));
  const auto st = rec.stop();
  EXPECT_FALSE(st.recording());
  EXPECT_EQ(st.dropped(), 0u);
  EXPECT_TRUE(st.last_error().empty()) << st.last_error();
  EXPECT_FALSE(rec.offer_frame(state(0), 0)) << "offers after stop are not recorded";

  std::vector<v1::RobotState> states;
  std::vector<v1::RequestRecord> requests;
  std::string schema_data;
  auto r = mcap::scan(file, [&](const mcap::MessageView& m) {
    ASSERT_NE(m.schema, nullptr);
    EXPECT_EQ(m.schema->encoding, "protobuf");
    EXPECT_EQ(m.channel->message_encoding, "protobuf");
    schema_data = m.schema->data;
    if (m.channel->topic == "/sai/robot_state") {
      EXPECT_EQ(m.schema->name, "sai.v1.RobotState");
      EXPECT_EQ(m.channel->metadata.at("sai.kind"), "telemetry");
      ASSERT_TRUE(
          states.emplace_back().ParseFromArray(m.data.data(), static_cast<int>(m.data.size())));
      EXPECT_EQ(m.publish_time_ns, states.size()) << "publish_time = Header.stamp_ns";
    } else if (m.channel->topic == "/sai/requests") {
      EXPECT_EQ(m.schema->name, "sai.v1.RequestRecord");
      ASSERT_TRUE(
          requests.emplace_back().ParseFromArray(m.data.data(), static_cast<int>(m.data.size())));
    }
  });
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->complete) << r->stop_reason;
  ASSERT_EQ(states.size(), 100u);
  EXPECT_DOUBLE_EQ(states[99].arms(0).position(0), 0.99);
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_FALSE(requests[0].accepted());
  EXPECT_EQ(requests[0].refusal(), "UNKNOWN_ARM: unknown arm 'nope'");
  EXPECT_EQ(requests[0].request().jog().arm(), "nope");
  EXPECT_EQ(requests[0].client_id(), "0102");
  EXPECT_EQ(requests[0].client_name(), "op");
  EXPECT_EQ(r->message_counts.size(), 4u);  // robot_state, timing, requests, record_status
  google::protobuf::FileDescriptorSet set;
  ASSERT_TRUE(set.ParseFromString(schema_data));
  ASSERT_EQ(set.file_size(), 1);
  EXPECT_EQ(set.file(0).package(), "sai.v1");
  ASSERT_EQ(r->attachments.size(), 1u);
  EXPECT_EQ(r->attachments[0].name, "robot.yaml");
  std::ifstream y(opts_.robot_file);
  const std::string yaml((std::istreambuf_iterator<char>(y)), std::istreambuf_iterator<char>());
  EXPECT_EQ(r->attachments[0].data, yaml);
}

TEST_F(RecorderTest, AFullQueueDropsAndCountsAndTheFileSaysSo) {
  opts_.queue_capacity = 1;
  record::Recorder rec(opts_);
  const auto file = dir_ / "drops.mcap";
  ASSERT_TRUE(rec.start(file).has_value());
  const int offered = 50000;
  int accepted = 0;
  for (int i = 0; i < offered; ++i) accepted += rec.offer_frame(state(i), i) ? 1 : 0;
  const auto st = rec.stop();
  EXPECT_EQ(static_cast<std::uint64_t>(accepted) + st.dropped(),
            static_cast<std::uint64_t>(offered));
  EXPECT_GT(st.dropped(), 0u) << "50000 offers into a queue of 1 without a drop";
  std::uint64_t written = 0, last_dropped = 0;
  auto r = mcap::scan(file, [&](const mcap::MessageView& m) {
    if (m.channel->topic == "/sai/robot_state") ++written;
    if (m.channel->topic == "/sai/record_status") {
      v1::RecordStatus s;
      ASSERT_TRUE(s.ParseFromArray(m.data.data(), static_cast<int>(m.data.size())));
      EXPECT_GE(s.dropped(), last_dropped);
      last_dropped = s.dropped();
    }
  });
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->complete) << r->stop_reason;
  EXPECT_EQ(written, static_cast<std::uint64_t>(accepted));
  EXPECT_EQ(last_dropped, st.dropped()) << "the last /sai/record_status holds every drop";
}

TEST_F(RecorderTest, DirectoryModeRotatesBySizeAndEveryFileIsComplete) {
  opts_.rotate_bytes = 30000;
  opts_.compression = mcap::Compression::kNone;  // sizes independent of how well zstd does
  opts_.chunk_size = 4000;
  record::Recorder rec(opts_);
  ASSERT_TRUE(rec.start_directory(dir_ / "rot").has_value());
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    while (!rec.offer_frame(state(i), i)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const auto st = rec.stop();
  EXPECT_GE(st.files(), 2u);
  std::uint64_t total = 0;
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_ / "rot")) {
    ++files;
    EXPECT_EQ(e.path().extension(), ".mcap");
    auto r = mcap::scan(e.path());
    ASSERT_TRUE(r.has_value());
    EXPECT_TRUE(r->complete) << e.path() << ": " << r->stop_reason;
    ASSERT_EQ(r->attachments.size(), 1u) << "every file carries the robot model";
    for (const auto& [id, c] : r->channels) {
      if (c.topic == "/sai/robot_state") total += r->message_counts[id];
    }
  }
  EXPECT_EQ(files, static_cast<int>(st.files()));
  EXPECT_EQ(total, static_cast<std::uint64_t>(n)) << "rotation loses or duplicates nothing";
}

TEST_F(RecorderTest, BadPathsAreRefusedWithThePath) {
  record::Recorder rec(opts_);
  auto no_ext = rec.start(dir_ / "a.txt");
  ASSERT_FALSE(no_ext.has_value());
  EXPECT_NE(no_ext.error().message.find("a.txt"), std::string::npos);
  auto no_dir = rec.start(dir_ / "missing" / "a.mcap");
  ASSERT_FALSE(no_dir.has_value());
  EXPECT_NE(no_dir.error().message.find("missing/a.mcap"), std::string::npos);
  std::ofstream(dir_ / "old.mcap") << "x";
  auto exists = rec.start(dir_ / "old.mcap");
  ASSERT_FALSE(exists.has_value());
  EXPECT_NE(exists.error().message.find("never overwritten"), std::string::npos);
  EXPECT_FALSE(rec.recording());
}

TEST_F(RecorderTest, ReplayHandsOutTheTelemetryAtTheRecordedSpacing) {
  const auto file = dir_ / "r.mcap";
  {
    record::Recorder rec(opts_);
    ASSERT_TRUE(rec.start(file).has_value());
    for (int i = 0; i < 10; ++i)
      ASSERT_TRUE(rec.offer_frame(state(i), 1'000'000'000 + i * 100'000'000LL));
    (void)rec.stop();
  }
  auto frames = record::load_telemetry(file);
  ASSERT_TRUE(frames.has_value()) << frames.error().message;
  ASSERT_EQ(frames->size(), 10u) << "record_status is not telemetry";
  EXPECT_TRUE((*frames)[3].frame.has_robot_state());

  record::Replayer rp;
  EXPECT_FALSE(rp.start(file, 0.0).has_value());
  EXPECT_FALSE(rp.start(dir_ / "none.mcap", 1.0).has_value());
  ASSERT_TRUE(rp.start(file, 2.0).has_value());
  std::vector<v1::Frame> out;
  // Loading runs on its own thread: the first due() after it sets t0 and hands out frame 0.
  const std::int64_t t0 = 5'000'000'000;
  for (int i = 0; i < 5000 && out.empty(); ++i) {
    rp.due(t0, out);
    if (out.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(out.size(), 1u);
  rp.due(t0 + 49'000'000, out);  // frame 1 is 100 ms later, i.e. 50 ms at speed 2
  EXPECT_EQ(out.size(), 1u);
  rp.due(t0 + 50'000'000, out);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_TRUE(rp.active());
  rp.due(t0 + 450'000'000, out);
  EXPECT_EQ(out.size(), 10u);
  EXPECT_FALSE(rp.active()) << "finished";
  EXPECT_DOUBLE_EQ(out[9].robot_state().arms(0).position(0), 0.09);
}

TEST(GatewayRecordControl, OnlyOperatorsStartRecordingsAndReplayNeedsTheLease) {
  auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  ASSERT_TRUE(m.has_value());
  auto c = host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
  ASSERT_TRUE(c.has_value());
  host::GatewayCore core(*c, *m);
  std::vector<v1::Frame> to_rt;
  std::int64_t now = 1'000'000'000;
  auto send = [&](const std::string& id, v1::Frame f) {
    proto::stamp(f, id, 1);
    const auto s = proto::encode(f);
    now += 1'000'000;
    return core.on_request(id, s.data(), s.size(), now, to_rt);
  };
  auto hello = [&](const std::string& id, v1::Role role) {
    v1::Frame f;
    f.mutable_hello()->set_client_name(id);
    f.mutable_hello()->set_role(role);
    return send(id, f);
  };
  v1::Frame start;
  start.mutable_record_control()->set_action(v1::RecordControl::START);
  start.mutable_record_control()->set_path("/tmp/x.mcap");
  v1::Frame status;
  status.mutable_record_control()->set_action(v1::RecordControl::STATUS);
  v1::Frame replay;
  replay.mutable_replay()->set_path("/tmp/x.mcap");
  hello("obs", v1::ROLE_OBSERVER);
  hello("op", v1::ROLE_OPERATOR);
  // No handler: unsupported, not a crash.
  EXPECT_EQ(send("op", start).error().code(), v1::Error::UNSUPPORTED);
  int calls = 0;
  core.set_control_handler([&](const v1::Frame& f) {
    ++calls;
    v1::Frame r;
    if (f.has_replay())
      r.mutable_ok();
    else
      r.mutable_record_status()->set_recording(true);
    return r;
  });
  EXPECT_EQ(send("obs", start).error().code(), v1::Error::NOT_PERMITTED);
  EXPECT_TRUE(send("obs", status).has_record_status()) << "any session may ask the status";
  EXPECT_TRUE(send("op", start).has_record_status());
  EXPECT_EQ(send("op", replay).error().code(), v1::Error::NO_LEASE);
  v1::Frame lease;
  lease.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
  ASSERT_TRUE(send("op", lease).has_lease_reply());
  EXPECT_TRUE(send("op", replay).has_ok());
  EXPECT_EQ(calls, 3);
  EXPECT_GE(core.client("obs")->errors, 1u);
}

}  // namespace

namespace {

// The 3-D scene (host/foxglove/scene.hpp), shared by the live Foxglove view and recordings.
TEST(SceneBuilder, CapsulesFollowTheArmAndObstaclesBecomePrimitives) {
  auto m = sai::robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  ASSERT_TRUE(m.has_value());
  sai::host::foxglove::SceneBuilder b(*m);
  sai::v1::RobotState rs;
  rs.set_robot("jaco2");
  auto* a = rs.add_arms();
  a->set_arm("arm");
  for (double q : m->arms[0].home) a->add_position(q);
  sai::v1::ObstacleSet os;
  auto add = [&](sai::v1::Obstacle::Shape shape, double x, double sx, double sy, double sz) {
    auto* o = os.add_obstacles();
    o->set_id(static_cast<std::uint32_t>(os.obstacles_size()));
    o->set_shape(shape);
    o->mutable_pose()->mutable_position()->set_x(x);
    o->mutable_pose()->mutable_orientation()->set_w(1.0);
    o->mutable_size()->set_x(sx);
    o->mutable_size()->set_y(sy);
    o->mutable_size()->set_z(sz);
  };
  add(sai::v1::Obstacle::SPHERE, 0.5, 0.1, 0, 0);
  add(sai::v1::Obstacle::BOX, 0.6, 0.1, 0.2, 0.3);
  add(sai::v1::Obstacle::CAPSULE, 0.7, 0.05, 0.4, 0);
  b.set_obstacles(os);
  ::foxglove::FrameTransforms tf;
  ::foxglove::SceneUpdate su;
  ASSERT_TRUE(b.build(rs, 1'500'000'000, tf, su));
  EXPECT_EQ(tf.transforms_size(), 7 + 2);  // link0..link7 and ee
  EXPECT_EQ(tf.transforms(0).parent_frame_id(), "world");
  EXPECT_EQ(tf.transforms(0).timestamp().seconds(), 1);
  EXPECT_EQ(tf.transforms(0).timestamp().nanos(), 500'000'000);
  ASSERT_EQ(su.deletions_size(), 1);
  EXPECT_EQ(su.deletions(0).type(), ::foxglove::SceneEntityDeletion::ALL);
  ASSERT_EQ(su.entities_size(), 4);
  EXPECT_EQ(su.entities(0).id(), "arm/capsules");
  EXPECT_EQ(su.entities(0).cylinders_size(), 3);
  EXPECT_EQ(su.entities(0).spheres_size(), 6);
  // The wrist capsule's far end sphere sits where the model's FK puts it.
  sai::kinematics::ChainState st;
  m->arms[0].chain.forward(m->arms[0].home, st);
  const auto& c = m->arms[0].capsules[2];
  const Eigen::Vector3d p1 = st.link[static_cast<std::size_t>(c.link)] * c.p1;
  const auto& s5 = su.entities(0).spheres(5);
  EXPECT_NEAR(s5.pose().position().x(), p1.x(), 1e-12);
  EXPECT_NEAR(s5.pose().position().z(), p1.z(), 1e-12);
  EXPECT_DOUBLE_EQ(s5.size().x(), 2 * c.radius);
  EXPECT_EQ(su.entities(1).spheres_size(), 1);
  EXPECT_DOUBLE_EQ(su.entities(1).spheres(0).size().x(), 0.2);  // diameter
  EXPECT_EQ(su.entities(2).cubes_size(), 1);
  EXPECT_DOUBLE_EQ(su.entities(2).cubes(0).size().z(), 0.3);
  EXPECT_EQ(su.entities(3).cylinders_size(), 1);
  EXPECT_EQ(su.entities(3).spheres_size(), 2);
  EXPECT_NEAR(su.entities(3).spheres(1).pose().position().z(), 0.2, 1e-12);  // half the length
  // A state of an unknown arm builds nothing.
  sai::v1::RobotState other;
  other.add_arms()->set_arm("nope");
  EXPECT_FALSE(b.build(other, 0, tf, su));
}

class RecorderScene : public sai::test::TempDirTest {
 protected:
  RecorderScene() : TempDirTest("recorder_scene") {}
};

TEST_F(RecorderScene, WithAModelTheRecordingHasTfAndSceneAtTheSceneRate) {
  std::filesystem::create_directories(dir_);
  auto m = sai::robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  ASSERT_TRUE(m.has_value());
  record::RecorderOptions o;
  o.model = std::make_shared<const sai::robot::RobotModel>(*m);
  o.scene_rate_hz = 10.0;
  record::Recorder rec(o);
  ASSERT_TRUE(rec.start(dir_ / "s.mcap").has_value());
  for (int i = 0; i < 100; ++i) {  // 1 s of states at 100 Hz
    sai::v1::Frame f;
    auto* a = f.mutable_robot_state()->add_arms();
    a->set_arm("arm");
    for (double q : m->arms[0].home) a->add_position(q);
    ASSERT_TRUE(rec.offer_frame(f, 1'000'000'000LL + i * 10'000'000LL));
  }
  (void)rec.stop();
  std::map<std::string, int> n;
  auto r = sai::mcap::scan(dir_ / "s.mcap", [&](const sai::mcap::MessageView& v) {
    ++n[v.channel->topic];
    if (v.channel->topic == "/tf") {
      EXPECT_EQ(v.schema->name, "foxglove.FrameTransforms");
    }
  });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(n["/sai/robot_state"], 100);
  EXPECT_EQ(n["/tf"], 10);
  EXPECT_EQ(n["/sai/scene"], 10);
}

}  // namespace
