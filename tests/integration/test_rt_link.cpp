// Who may command the robot, at sai-rt (issue 13 §2): a client that talks to sai-rt's command
// socket directly, bypassing sai-host's lease, CURVE, workspace box and rate limits, gets no
// further than one that goes through sai-host: sai-rt drops frames from any other source id and
// validates every field again. The link's defaults: a private ipc:// folder (0700, created by
// sai-rt) that sai-host finds by itself; a non-loopback tcp:// link only with CURVE, which admits
// only the host's key. Behaviour is observed on sai-rt's own state stream.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include <gtest/gtest.h>

#include "proto/codec.hpp"
#include "proto/curve_keys.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace fs = std::filesystem;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

using test::run_cmd;
using test::slurp;

// A raw sai-rt peer: PUB to its command socket, SUB to its state socket (optionally as a CURVE
// client with `secret`, against the server key `server`).
struct RawPeer {
  zmq::context_t ctx;
  zmq::socket_t pub{ctx, zmq::socket_type::pub};
  zmq::socket_t sub{ctx, zmq::socket_type::sub};
  std::uint64_t seq = 0;
  RawPeer(const std::string& cmd_ep, const std::string& state_ep, const std::string& server = {},
          const std::string& secret = {}) {
    for (auto* s : {&pub, &sub}) {
      s->set(zmq::sockopt::linger, 0);
      if (!secret.empty()) {
        s->set(zmq::sockopt::curve_serverkey, server);
        s->set(zmq::sockopt::curve_secretkey, secret);
        s->set(zmq::sockopt::curve_publickey, *proto::curve_public_of(secret));
      }
    }
    sub.set(zmq::sockopt::subscribe, "");
    pub.connect(cmd_ep);
    sub.connect(state_ep);
  }
  void send(v1::Frame f, const std::string& source = "sai-host") {
    proto::stamp(f, source, ++seq);
    const std::string s = proto::encode(f);
    pub.send(zmq::buffer(s), zmq::send_flags::none);
  }
  // The next frame on the state stream that satisfies pred, within timeout_s.
  template <class Pred>
  std::optional<v1::Frame> wait(Pred pred, double timeout_s = 10.0) {
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
    while (std::chrono::steady_clock::now() < end) {
      zmq::pollitem_t it[] = {{static_cast<void*>(sub), 0, ZMQ_POLLIN, 0}};
      zmq::poll(it, 1, std::chrono::milliseconds(50));
      zmq::message_t m;
      while (sub.recv(m, zmq::recv_flags::dontwait)) {
        auto f = proto::decode(m.data(), m.size(), 1 << 20);
        if (f && pred(*f)) return *f;
      }
    }
    return std::nullopt;
  }
};

v1::Frame goal(double x, double y, double z, double w = 1.0, const std::string& arm = "arm") {
  v1::Frame f;
  f.mutable_goal()->set_arm(arm);
  *f.mutable_goal()->mutable_pose() = client::make_pose(x, y, z, w, 0, 0, 0);
  return f;
}

bool has_arm(const v1::Frame& f) { return f.has_robot_state() && f.robot_state().arms_size() > 0; }

class RtLink : public test::ProcessTest {
 protected:
  RtLink() : ProcessTest("sai_rt_link") {}
  void start_rt(std::vector<std::string> extra) {
    std::vector<std::string> a{kBin + "/rt/sai-rt", "--robot", kRobot,      "--hal", "sim",
                               "--duration",        "120",     "--planner", "rmrc"};
    a.insert(a.end(), extra.begin(), extra.end());
    rt_.start(a, dir_ / "rt.log");
  }
  // frames_rejected of the next statistics frame (sent at 1 Hz).
  std::optional<std::uint64_t> rejected(RawPeer& p) {
    auto t = p.wait([](const v1::Frame& f) { return f.has_timing(); }, 5.0);
    if (!t) return std::nullopt;
    return t->timing().frames_rejected();
  }
};

TEST_F(RtLink, DirectClientGetsEveryFieldValidatedBySaiRt) {
  start_rt({"--host-endpoint", rt_ep_});
  RawPeer p(rt_ep_ + ".cmd", rt_ep_ + ".state");
  auto s0 = p.wait(has_arm);
  ASSERT_TRUE(s0.has_value()) << "no state from sai-rt";
  const auto home = s0->robot_state().arms(0).ee_pose().position();
  v1::Frame hb;
  hb.mutable_heartbeat();
  // PUB drops what it sends before the connection is up: heartbeat until sai-rt counts one.
  std::optional<v1::Frame> t0;
  for (int i = 0; i < 100 && !t0; ++i) {
    p.send(hb);
    t0 = p.wait(
        [](const v1::Frame& f) { return f.has_timing() && f.timing().frames_received() > 0; }, 0.2);
  }
  ASSERT_TRUE(t0.has_value()) << "sai-rt never heard the raw peer";
  const std::uint64_t rejected0 = t0->timing().frames_rejected();

  // Each of these passes the old sai-rt and moves (or could move) the arm.
  std::vector<v1::Frame> bad;
  bad.push_back(goal(5.0, 0.0, 0.5));                              // outside the workspace box
  bad.push_back(goal(home.x(), home.y(), -2.0));                   // below the table
  bad.push_back(goal(home.x(), home.y(), home.z(), 0.5));          // quaternion norm 0.5
  bad.push_back(goal(home.x(), home.y(), home.z(), 1.0, "left"));  // no such arm
  {
    v1::Frame j;
    j.mutable_jog()->set_arm("arm");
    for (int k = 0; k < 7; ++k) j.mutable_jog()->add_velocity(k == 0 ? 50.0 : 0.0);  // 50 rad/s
    bad.push_back(j);
  }
  {
    v1::Frame o;
    auto* ob = o.mutable_obstacles()->add_obstacles();
    ob->set_shape(static_cast<v1::Obstacle::Shape>(9));  // unknown shape
    ob->mutable_size()->set_x(0.1);
    bad.push_back(o);
  }
  {
    v1::Frame o;
    for (int k = 0; k < 40; ++k)
      o.mutable_obstacles()->add_obstacles()->mutable_size()->set_x(0.01);
    bad.push_back(o);  // more than 32 (was silently truncated)
  }
  {
    v1::Frame o;
    o.mutable_obstacles()->set_arm("left");  // unknown arm (was applied to every arm)
    o.mutable_obstacles()->add_obstacles()->mutable_size()->set_x(0.05);
    bad.push_back(o);
  }
  {
    v1::Frame m;
    m.mutable_set_mode()->set_mode(static_cast<v1::Mode>(17));
    bad.push_back(m);
  }
  for (const auto& f : bad) p.send(f);
  // A well-formed goal with another source id: not from the host, dropped.
  p.send(goal(home.x(), home.y() + 0.05, home.z()), "evil");
  p.send(hb);

  const std::uint64_t expected = rejected0 + bad.size() + 1;
  auto t1 = p.wait([&](const v1::Frame& f) {
    return f.has_timing() && f.timing().frames_rejected() >= expected;
  });
  ASSERT_TRUE(t1.has_value()) << "sai-rt did not reject all " << bad.size() + 1 << " bad frames\n"
                              << slurp(dir_ / "rt.log");
  EXPECT_EQ(t1->timing().frames_rejected(), expected);
  EXPECT_EQ(t1->timing().goals_received(), 0u);
  EXPECT_EQ(t1->timing().jogs_received(), 0u);
  // Nothing reached the planner or the servo loop: no goal, the arm where it was.
  auto s1 = p.wait(has_arm);
  ASSERT_TRUE(s1.has_value());
  const auto& a1 = s1->robot_state().arms(0);
  EXPECT_FALSE(a1.goal_active());
  EXPECT_NEAR(a1.ee_pose().position().x(), home.x(), 1e-3);
  EXPECT_NEAR(a1.ee_pose().position().y(), home.y(), 1e-3);
  EXPECT_NEAR(a1.ee_pose().position().z(), home.z(), 1e-3);
  const std::string log = slurp(dir_ / "rt.log");
  EXPECT_NE(log.find("outside the workspace"), std::string::npos) << log;
  EXPECT_NE(log.find("not a known shape"), std::string::npos) << log;
  EXPECT_NE(log.find("header.source 'evil'"), std::string::npos) << log;

  // The channel works: the same goal from the host's source id is taken.
  p.send(goal(home.x(), home.y() + 0.05, home.z()));
  auto s2 = p.wait(
      [](const v1::Frame& f) { return has_arm(f) && f.robot_state().arms(0).goal_active(); });
  EXPECT_TRUE(s2.has_value()) << "a valid goal from sai-host's source id was not taken";
}

TEST_F(RtLink, DefaultLinkIsPrivateIpcAndSaiHostFindsIt) {
  const fs::path xdg = dir_ / "xdg";
  fs::create_directories(xdg);
  ::setenv("XDG_RUNTIME_DIR", xdg.c_str(), 1);  // inherited by the children
  start_rt({"--host"});
  host_.start(
      {kBin + "/host/sai-host", "serve", "--robot", kRobot, "--insecure", "--listen", op_ep_},
      dir_ / "host.log");
  ::unsetenv("XDG_RUNTIME_DIR");
  client::ClientOptions o;
  o.endpoint = op_ep_;
  o.insecure = true;
  o.name = "probe";
  o.role = v1::ROLE_OBSERVER;
  std::unique_ptr<client::Client> c;
  for (int i = 0; i < 20 && !c; ++i) {
    auto r = client::Client::connect(o);
    if (r)
      c = std::move(*r);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  ASSERT_NE(c, nullptr);
  bool linked = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (!linked && std::chrono::steady_clock::now() < end) {
    auto st = c->status();
    linked = st && st->rt_link_ok() && st->state().host_link_ok();
    if (!linked) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(linked) << "sai-host did not reach sai-rt on the default link";
  struct stat st {};
  ASSERT_EQ(::stat((xdg / "sai").c_str(), &st), 0) << "sai-rt did not create its run folder";
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_TRUE(fs::exists(xdg / "sai" / "rt.cmd"));
}

TEST_F(RtLink, OpenFoldersAndNonLoopbackTcpAreRefused) {
  // An ipc folder that others may enter.
  const fs::path open_dir = dir_ / "open";
  fs::create_directories(open_dir);
  ASSERT_EQ(::chmod(open_dir.c_str(), 0755), 0);
  int rc = -1;
  std::string out = run_cmd(kBin + "/rt/sai-rt --robot " + kRobot +
                                " --duration 1 --host-endpoint ipc://" + (open_dir / "rt").string(),
                            &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("chmod 700 " + open_dir.string()), std::string::npos) << out;
  // tcp:// on every interface, without CURVE.
  out = run_cmd(
      kBin + "/rt/sai-rt --robot " + kRobot + " --duration 1 --host-endpoint tcp://0.0.0.0:17650",
      &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("--rt-keys"), std::string::npos) << out;
  // sai-host's side: commands to a remote sai-rt without CURVE.
  out = run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --insecure --listen ipc://" +
                    (dir_ / "op").string() + " --rt tcp://192.0.2.7:7600 --duration 1",
                &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("--rt-keys"), std::string::npos) << out;
}

TEST_F(RtLink, CurveLinkAdmitsOnlyTheHostKey) {
  const fs::path keys = dir_ / "rtkeys";
  for (const char* n : {"rt", "host", "rogue"}) {
    auto kp = proto::generate_curve_keypair();
    ASSERT_TRUE(kp.has_value());
    ASSERT_TRUE(proto::write_curve_keypair(*kp, keys / n).has_value());
  }
  std::mt19937 rng(static_cast<unsigned>(::getpid()));
  const int port = 20000 + static_cast<int>(rng() % 20000) * 2;
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(port);
  // A group-readable rt.key is refused, with the fix.
  ASSERT_EQ(::chmod((keys / "rt.key").c_str(), 0640), 0);
  int rc = -1;
  std::string out =
      run_cmd(kBin + "/rt/sai-rt --robot " + kRobot + " --duration 1 --host-endpoint " + ep +
                  " --rt-keys " + keys.string(),
              &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("chmod 600 " + (keys / "rt.key").string()), std::string::npos) << out;
  ASSERT_EQ(::chmod((keys / "rt.key").c_str(), 0600), 0);

  start_rt({"--host-endpoint", ep, "--rt-keys", keys.string()});
  host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--insecure", "--listen",
               op_ep_, "--rt", ep, "--rt-keys", keys.string()},
              dir_ / "host.log");
  // The host (its key) gets state and is heard.
  const std::string rt_pub = *proto::read_curve_key(keys / "rt.pub");
  RawPeer host_like(ep, "tcp://127.0.0.1:" + std::to_string(port + 1), rt_pub,
                    *proto::read_curve_key(keys / "host.key"));
  auto s = host_like.wait(
      [](const v1::Frame& f) { return has_arm(f) && f.robot_state().host_link_ok(); }, 15.0);
  ASSERT_TRUE(s.has_value()) << "no state with the host's key\n"
                             << slurp(dir_ / "rt.log") << slurp(dir_ / "host.log");
  const auto home = s->robot_state().arms(0).ee_pose().position();
  // Another key never completes the handshake: no state, and its goal is never taken.
  RawPeer rogue(ep, "tcp://127.0.0.1:" + std::to_string(port + 1), rt_pub,
                *proto::read_curve_key(keys / "rogue.key"));
  EXPECT_FALSE(rogue.wait([](const v1::Frame&) { return true; }, 2.0).has_value());
  for (int i = 0; i < 20; ++i) {
    rogue.send(goal(home.x(), home.y() + 0.05, home.z()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // A plain (no CURVE) peer neither.
  RawPeer plain(ep, "tcp://127.0.0.1:" + std::to_string(port + 1));
  EXPECT_FALSE(plain.wait([](const v1::Frame&) { return true; }, 1.0).has_value());
  plain.send(goal(home.x(), home.y() + 0.05, home.z()));
  auto after = host_like.wait([](const v1::Frame& f) { return f.has_timing(); }, 5.0);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->timing().goals_received(), 0u);
  auto s2 = host_like.wait(has_arm);
  ASSERT_TRUE(s2.has_value());
  EXPECT_FALSE(s2->robot_state().arms(0).goal_active());
  EXPECT_NE(slurp(dir_ / "rt.log").find("not --rt-keys host.pub"), std::string::npos)
      << slurp(dir_ / "rt.log");
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

}  // namespace
