// The SAI bridge end to end (issue 4 §6): sai-rt (sim HAL) + sai-host + clients on loopback
// (ipc:// paths in a per-test temp dir, so tests run in parallel). Behaviour is asserted; the
// latency figures are printed, never asserted.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include <gtest/gtest.h>

#include "proto/codec.hpp"
#include "proto/curve_keys.hpp"
#include "support/json.hpp"
#include "support/process.hpp"
#include "support/wait.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace fs = std::filesystem;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

using test::run_cmd;
using test::slurp;

// The number before `what` in sai-host's closing statistics line ("N refused"); -1 when absent.
int zap_count(const std::string& log, const std::string& what) {
  std::smatch m;
  if (!std::regex_search(log, m, std::regex("([0-9]+) " + what))) return -1;
  return std::stoi(m[1]);
}

class Bridge : public test::ProcessTest {
 protected:
  Bridge() : ProcessTest("sai_bridge") {}
  void start_rt(std::vector<std::string> extra = {}) {
    std::vector<std::string> a{
        kBin + "/rt/sai-rt", "--robot", kRobot, "--hal", "sim", "--duration", "120",
        "--host-endpoint",   rt_ep_};
    a.insert(a.end(), extra.begin(), extra.end());
    rt_.start(a, dir_ / "rt.log");
  }
  void start_host(std::vector<std::string> security = {"--insecure"}) {
    std::vector<std::string> a{
        kBin + "/host/sai-host", "serve", "--robot", kRobot, "--listen", op_ep_, "--rt", rt_ep_};
    a.insert(a.end(), security.begin(), security.end());
    host_.start(a, dir_ / "host.log");
  }
  client::ClientOptions opts(const std::string& name, v1::Role role = v1::ROLE_OPERATOR) {
    client::ClientOptions o;
    o.endpoint = op_ep_;
    o.insecure = true;
    o.name = name;
    o.role = role;
    o.timeout_ms = test::scaled_ms(3000);
    return o;
  }
  std::unique_ptr<client::Client> connect(const client::ClientOptions& o) {
    for (int i = 0; i < 4; ++i) {
      auto c = client::Client::connect(o);
      if (c) return std::move(*c);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return nullptr;
  }
  // Waits (bounded) for an arm state satisfying pred in the telemetry.
  template <class Pred>
  std::optional<v1::ArmState> wait_state(client::Client& c, Pred pred, int seconds = 10) {
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(test::scaled(seconds));
    while (std::chrono::steady_clock::now() < end) {
      auto f = c.next_telemetry(100);
      if (f && f->has_robot_state() && f->robot_state().arms_size() > 0 &&
          pred(f->robot_state().arms(0))) {
        return f->robot_state().arms(0);
      }
    }
    return std::nullopt;
  }
  // Waits (bounded) until sai-rt's state says it hears the host.
  bool wait_linked(client::Client& c, int seconds = 10) {
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(test::scaled(seconds));
    while (std::chrono::steady_clock::now() < end) {
      auto f = c.next_telemetry(100);
      if (f && f->has_robot_state() && f->robot_state().host_link_ok()) return true;
    }
    return false;
  }
  v1::Frame teleop(double x, double y, double z, const v1::Quat& q, std::uint64_t seq) {
    v1::Frame f;
    auto* t = f.mutable_teleop();
    t->set_arm("arm");
    *t->mutable_pose() = client::make_pose(x, y, z, q.w(), q.x(), q.y(), q.z());
    t->set_sample_seq(seq);
    return f;
  }
  std::string saictl(const std::string& args, int* rc = nullptr) {
    return run_cmd(kBin + "/tools/saictl --insecure --connect " + op_ep_ + " " + args, rc);
  }
};

TEST_F(Bridge, StreamedLetterIsTrackedAndLatencyIsReported) {
  start_rt();
  start_host();
  auto c = connect(opts("probe", v1::ROLE_OBSERVER));
  ASSERT_NE(c, nullptr);
  ASSERT_TRUE(wait_state(*c, [](const v1::ArmState&) { return true; }).has_value());
  const std::string out = saictl("stream A --settle 1.5 --json");
  std::printf("%s", out.c_str());
  const auto j = test::last_json_object(out);
  ASSERT_TRUE(j.is_object()) << out;
  const double rms = j.at("path_error_rms_mm").get<double>();
  const double final_mm = j.at("final_error_mm").get<double>();
  EXPECT_EQ(j.at("errors").get<int>(), 0) << out;
  // The end effector follows the 20 cm letter: loose bounds (the VM stalls), but far below the
  // letter's size.
  EXPECT_LT(rms, 40.0) << out;
  EXPECT_LT(final_mm, 20.0) << out;
  EXPECT_EQ(j.at("state"), "enabled") << out;
  // End-to-end latency, operator sample -> servo command applied (reported, not asserted).
  const std::string bench = saictl("bench --rate 500 --duration 1.5");
  std::printf("%s", bench.c_str());
  EXPECT_NE(bench.find("end-to-end latency"), std::string::npos) << bench;
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

TEST_F(Bridge, MalformedInputGetsErrorsAndChangesNothing) {
  start_rt();
  start_host();
  auto c = connect(opts("fuzzer"));
  ASSERT_NE(c, nullptr);
  auto before = wait_state(*c, [](const v1::ArmState&) { return true; });
  ASSERT_TRUE(before.has_value());
  std::mt19937 rng(11);
  int errors = 0;
  auto expect_error = [&](const std::string& bytes, std::optional<v1::Error::Code> code) {
    auto r = c->request_raw(bytes);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_TRUE(r->has_error()) << r->DebugString();
    if (code) {
      EXPECT_EQ(r->error().code(), *code) << r->error().message();
    }
    ++errors;
  };
  for (int i = 0; i < 50; ++i) {
    std::string junk(1 + rng() % 500, '\0');
    for (auto& ch : junk) ch = static_cast<char>(rng());
    auto r = c->request_raw(junk);
    ASSERT_TRUE(r.has_value());
    if (r->has_error()) ++errors;
  }
  expect_error("", v1::Error::MALFORMED);
  expect_error(std::string(100000, 'x'), v1::Error::TOO_LARGE);
  auto q = before->ee_pose().orientation();
  v1::Frame good = teleop(0.4, 0.0, 0.5, q, 1);
  proto::stamp(good, "fuzzer", 1);
  std::string bytes = proto::encode(good);
  expect_error(bytes.substr(0, bytes.size() / 2), std::nullopt);  // truncated
  v1::Frame wrong = good;
  wrong.mutable_header()->set_version(99);
  expect_error(proto::encode(wrong), v1::Error::BAD_VERSION);
  v1::Frame nan = teleop(std::nan(""), 0.0, 0.5, q, 2);
  proto::stamp(nan, "fuzzer", 2);
  expect_error(proto::encode(nan), v1::Error::NOT_FINITE);
  // Without the lease, then with it: unknown arm, out of the workspace.
  expect_error(bytes, v1::Error::NO_LEASE);
  ASSERT_TRUE(c->acquire_lease().has_value());
  v1::Frame arm = good;
  arm.mutable_teleop()->set_arm("tentacle");
  expect_error(proto::encode(arm), v1::Error::UNKNOWN_ARM);
  v1::Frame far = teleop(3.0, 0.0, 0.5, q, 3);
  proto::stamp(far, "fuzzer", 3);
  expect_error(proto::encode(far), v1::Error::OUT_OF_RANGE);
  // Counters, processes alive, robot state unaffected.
  auto st = c->status();
  ASSERT_TRUE(st.has_value()) << st.error().message;
  std::uint64_t counted = 0;
  for (const auto& cl : st->clients()) {
    if (cl.name() == "fuzzer") counted = cl.errors();
  }
  EXPECT_GE(counted, static_cast<std::uint64_t>(errors));
  EXPECT_GT(st->malformed_frames(), 0u);
  auto after = wait_state(*c, [](const v1::ArmState&) { return true; });
  ASSERT_TRUE(after.has_value());
  EXPECT_NE(after->state(), v1::SAFETY_ENABLED);
  EXPECT_NE(after->state(), v1::SAFETY_FAULT);
  for (int j = 0; j < before->position_size(); ++j) {
    EXPECT_NEAR(after->position(j), before->position(j), 1e-3);
  }
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

TEST_F(Bridge, LeaseConflictBetweenTwoOperators) {
  start_rt();
  start_host();
  auto a = connect(opts("alice"));
  auto b = connect(opts("bob"));
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  ASSERT_TRUE(a->acquire_lease().has_value());
  auto r = b->acquire_lease();
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("LEASE_HELD"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("alice"), std::string::npos) << r.error().message;
  ASSERT_TRUE(a->release_lease().has_value());
  EXPECT_TRUE(b->acquire_lease().has_value());
}

TEST_F(Bridge, UnauthorizedCurveKeyIsRefused) {
  for (const auto& p : {dir_ / "keys" / "server", dir_ / "keys" / "clients" / "operators" / "good",
                        dir_ / "rogue"}) {
    auto kp = proto::generate_curve_keypair();
    ASSERT_TRUE(kp.has_value());
    ASSERT_TRUE(proto::write_curve_keypair(*kp, p).has_value());
  }
  start_rt();
  start_host({"--keys", (dir_ / "keys").string()});
  auto o = opts("good");
  o.insecure = false;
  o.server_key_file = (dir_ / "keys" / "server.pub").string();
  o.key_file = (dir_ / "keys" / "clients" / "operators" / "good.key").string();
  auto good = connect(o);
  ASSERT_NE(good, nullptr);
  EXPECT_TRUE(good->status().has_value());
  o.name = "rogue";
  o.key_file = (dir_ / "rogue.key").string();
  o.timeout_ms = 1500;
  auto rogue = client::Client::connect(o);
  EXPECT_FALSE(rogue.has_value());
  // No key at all (plain client against a CURVE server) is refused too.
  auto plain = opts("plain");
  plain.timeout_ms = 1500;
  EXPECT_FALSE(client::Client::connect(plain).has_value());
  EXPECT_TRUE(host_.alive());
  host_.stop();
  // sai-host's closing line counts the ZAP decisions: the good key admitted, the rogue refused.
  // (The word "refused" alone is always printed, also as "0 refused".)
  const std::string log = slurp(dir_ / "host.log");
  EXPECT_GE(zap_count(log, "keys admitted"), 1) << log;
  EXPECT_GE(zap_count(log, "refused"), 1) << log;
}

TEST(BridgeCheck, ZapCountReadsTheNumberNotTheWord) {
  const std::string line =
      "sai-host: stopped; 3 requests, 2 keys admitted, 0 refused, 0 lease expiries";
  EXPECT_EQ(zap_count(line, "keys admitted"), 2);
  EXPECT_EQ(zap_count(line, "refused"), 0);  // the old find("refused") check passed on this line
  EXPECT_EQ(zap_count("no summary", "refused"), -1);
}

TEST_F(Bridge, HostKilledThenSaiRtHolds) {
  start_rt();
  start_host();
  auto c = connect(opts("op"));
  ASSERT_NE(c, nullptr);
  auto s0 = wait_state(*c, [](const v1::ArmState&) { return true; });
  ASSERT_TRUE(s0.has_value());
  ASSERT_TRUE(c->acquire_lease().has_value());
  const auto p = s0->ee_pose().position();
  std::uint64_t seq = 0;
  // Stream a slow motion until the arm is enabled.
  std::optional<v1::ArmState> en;
  const int tries = static_cast<int>(300 * test::time_scale());
  for (int i = 0; i < tries && !en; ++i) {
    (void)c->send_async(
        teleop(p.x(), p.y() + 0.0002 * i, p.z(), s0->ee_pose().orientation(), ++seq));
    c->poll_replies(0);
    auto f = c->next_telemetry(10);
    if (f && f->has_robot_state() && f->robot_state().arms(0).state() == v1::SAFETY_ENABLED) {
      en = f->robot_state().arms(0);
    }
  }
  ASSERT_TRUE(en.has_value());
  // Listen to sai-rt directly, then kill the host.
  zmq::context_t ctx;
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.connect(rt_ep_ + ".state");
  host_.stop(SIGKILL);
  bool held = false, link_down = false;
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(test::scaled(10.0));
  while (std::chrono::steady_clock::now() < end && !(held && link_down)) {
    zmq::message_t m;
    zmq::pollitem_t it[] = {{static_cast<void*>(sub), 0, ZMQ_POLLIN, 0}};
    zmq::poll(it, 1, std::chrono::milliseconds(100));
    if (!sub.recv(m, zmq::recv_flags::dontwait)) continue;
    auto f = proto::decode(m.data(), m.size());
    if (!f || !f->has_robot_state()) continue;
    link_down = !f->robot_state().host_link_ok();
    held = f->robot_state().arms(0).state() == v1::SAFETY_HOLD;
  }
  EXPECT_TRUE(held);
  EXPECT_TRUE(link_down);
  EXPECT_TRUE(rt_.alive());
}

TEST_F(Bridge, SilentOperatorLosesTheLeaseAndTheRobotHolds) {
  start_rt();
  start_host();
  auto op = connect(opts("op"));
  auto obs = connect(opts("obs", v1::ROLE_OBSERVER));
  ASSERT_NE(op, nullptr);
  ASSERT_NE(obs, nullptr);
  auto s0 = wait_state(*obs, [](const v1::ArmState&) { return true; });
  ASSERT_TRUE(s0.has_value());
  ASSERT_TRUE(op->acquire_lease().has_value());
  const auto p = s0->ee_pose().position();
  std::uint64_t seq = 0;
  std::optional<v1::ArmState> en;
  const int tries = static_cast<int>(300 * test::time_scale());
  for (int i = 0; i < tries && !en; ++i) {
    (void)op->send_async(
        teleop(p.x(), p.y() + 0.0002 * i, p.z(), s0->ee_pose().orientation(), ++seq));
    op->poll_replies(0);
    auto f = obs->next_telemetry(10);
    if (f && f->has_robot_state() && f->robot_state().arms(0).state() == v1::SAFETY_ENABLED) {
      en = f->robot_state().arms(0);
    }
  }
  ASSERT_TRUE(en.has_value());
  // The operator goes silent (no release): the lease expires and the robot holds.
  bool expired = false;
  for (int i = 0; i < 100 * test::time_scale() && !expired; ++i) {
    auto st = obs->status();
    ASSERT_TRUE(st.has_value());
    expired = st->lease_holder().empty();
    if (!expired) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(expired);
  // The lease expiry cancels the goal and holds the arm: user-hold, or stale-command when the
  // cancelled goal's plans ran out before the hold arrived. The operator sends nothing after the
  // expiry, so no fresh input can re-enable the arm: either hold is final. (A stall-induced
  // stale-command frame queued from before the expiry is skipped by waiting for the status.)
  auto held = wait_state(*obs, [](const v1::ArmState& a) {
    return a.state() == v1::SAFETY_HOLD &&
           (a.reason() == "user-hold" || a.reason() == "stale-command");
  });
  ASSERT_TRUE(held.has_value()) << "no hold after the lease expired";
  // And it stays held: no frame after it shows the arm enabled again.
  for (int i = 0; i < 50; ++i) {
    auto f = obs->next_telemetry(20);
    if (f && f->has_robot_state() && f->robot_state().arms_size() > 0) {
      EXPECT_NE(f->robot_state().arms(0).state(), v1::SAFETY_ENABLED) << "re-enabled after expiry";
    }
  }
  // Its next command is refused.
  v1::Frame f = teleop(p.x(), p.y(), p.z(), s0->ee_pose().orientation(), ++seq);
  auto r = op->request(f);
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_error());
  EXPECT_EQ(r->error().code(), v1::Error::NO_LEASE);
}

}  // namespace

// Motion authority end to end (issue 13 §1): `saictl estop` returns only once sai-rt's state
// shows the latch; after the reset the arm does not drive back to the goal it had before.
TEST_F(Bridge, EstopIsConfirmedAndResetDoesNotRedriveTheOldGoal) {
  start_rt();
  start_host();
  auto c = connect(opts("op"));
  ASSERT_NE(c, nullptr);
  // The host -> sai-rt link is PUB/SUB: a goal sent before sai-rt hears the host is lost (slow
  // joiner). Wait until sai-rt reports the link (host_link_ok), then take the state to aim from.
  ASSERT_TRUE(wait_linked(*c)) << "sai-rt never reported the host link";
  auto s0 = wait_state(*c, [](const v1::ArmState&) { return true; });
  ASSERT_TRUE(s0.has_value());
  ASSERT_TRUE(c->acquire_lease().has_value());
  // Renews the lease while waiting (bounded) for an arm state satisfying pred.
  auto pump = [&](auto pred, double seconds) -> std::optional<v1::ArmState> {
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(test::scaled(seconds));
    auto renew = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() < end) {
      if (std::chrono::steady_clock::now() >= renew) {
        v1::Frame l;
        l.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
        (void)c->send_async(l);
        renew += std::chrono::milliseconds(200);
      }
      c->poll_replies(0);
      auto f = c->next_telemetry(20);
      if (f && f->has_robot_state() && f->robot_state().arms_size() > 0 &&
          pred(f->robot_state().arms(0))) {
        return f->robot_state().arms(0);
      }
    }
    return std::nullopt;
  };
  const auto p = s0->ee_pose().position();
  v1::Frame g;
  g.mutable_goal()->set_arm("arm");
  const auto& q = s0->ee_pose().orientation();
  *g.mutable_goal()->mutable_pose() =
      client::make_pose(p.x(), p.y() + 0.15, p.z(), q.w(), q.x(), q.y(), q.z());
  ASSERT_TRUE(c->simple(g).has_value());
  auto moving = [](const v1::ArmState& a) {
    double m = 0.0;
    for (double v : a.command()) m = std::max(m, std::abs(v));
    return a.state() == v1::SAFETY_ENABLED && m > 0.01;
  };
  ASSERT_TRUE(pump(moving, 15.0).has_value()) << "the goal did not start the arm";
  // saictl runs in another thread while this operator keeps renewing its lease: the 1-s lease
  // must not expire during the call (under TSan starting saictl and its confirmation took longer
  // than that, and the reset below was refused for want of the lease).
  int rc = -1;
  auto estop = std::async(std::launch::async, [&] {
    return saictl("estop --timeout-ms " + std::to_string(test::scaled_ms(2000)), &rc);
  });
  auto stopped = [](const v1::ArmState& a) {
    double m = 0.0;
    for (double v : a.command()) m = std::max(m, std::abs(v));
    return a.estop_latched() && a.state() == v1::SAFETY_HOLD && m == 0.0;
  };
  const bool was_stopped = pump(stopped, 10.0).has_value();
  while (estop.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready) {
    (void)pump([](const v1::ArmState&) { return false; }, 0.05);  // renews the lease meanwhile
  }
  const std::string out = estop.get();
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("e-stop latched"), std::string::npos) << out;
  ASSERT_TRUE(was_stopped);
  v1::Frame r;
  r.mutable_reset();
  ASSERT_TRUE(c->simple(r).has_value());
  ASSERT_TRUE(pump([](const v1::ArmState& a) { return !a.estop_latched(); }, 5.0).has_value());
  // 2 s after the reset: the old goal never moves the arm again.
  const auto redriven = pump(
      [](const v1::ArmState& a) {
        double m = 0.0;
        for (double v : a.command()) m = std::max(m, std::abs(v));
        return a.state() == v1::SAFETY_ENABLED || m > 0.0;
      },
      2.0);
  EXPECT_FALSE(redriven.has_value())
      << "after the reset the arm moved: " << (redriven ? redriven->DebugString() : "");
}

// Without sai-rt nothing confirms the latch: saictl estop says so and exits non-zero.
TEST_F(Bridge, EstopWithoutSaiRtIsNotConfirmed) {
  start_host();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  int rc = 0;
  std::string out;
  for (int i = 0; i < 4; ++i) {  // the host may still be starting: retry a connect failure
    out = saictl("estop", &rc);
    if (out.find("NOT confirmed") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("NOT confirmed"), std::string::npos) << out;
}
