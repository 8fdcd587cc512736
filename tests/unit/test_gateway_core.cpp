// GatewayCore without sockets: sessions, lease conflicts and expiry, validation of every field
// -> Error replies and per-client counters, nothing forwarded for bad input.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "host/gateway/gateway_core.hpp"

namespace {

using namespace sai;

constexpr std::int64_t kMs = 1000000;

class GatewayCoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    ASSERT_TRUE(m.has_value()) << m.error().message;
    model_ = *m;
    auto c = host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
    ASSERT_TRUE(c.has_value()) << c.error().message;
    core_ = std::make_unique<host::GatewayCore>(*c, model_);
  }
  v1::Frame send(const std::string& id, v1::Frame f) {
    proto::stamp(f, id, ++seq_);
    const auto s = proto::encode(f);
    now_ += kMs;
    return core_->on_request(id, s.data(), s.size(), now_, to_rt_);
  }
  v1::Frame hello(const std::string& id, v1::Role role = v1::ROLE_OPERATOR) {
    v1::Frame f;
    f.mutable_hello()->set_client_name(id);
    f.mutable_hello()->set_role(role);
    return send(id, f);
  }
  v1::Frame lease(const std::string& id, v1::LeaseRequest::Action a = v1::LeaseRequest::ACQUIRE) {
    v1::Frame f;
    f.mutable_lease()->set_action(a);
    return send(id, f);
  }
  v1::Frame teleop(const std::string& id, double x, double y, double z,
                   const std::string& arm = "arm") {
    v1::Frame f;
    f.mutable_teleop()->set_arm(arm);
    auto* p = f.mutable_teleop()->mutable_pose();
    p->mutable_position()->set_x(x);
    p->mutable_position()->set_y(y);
    p->mutable_position()->set_z(z);
    p->mutable_orientation()->set_w(1.0);
    return send(id, f);
  }
  robot::RobotModel model_;
  std::unique_ptr<host::GatewayCore> core_;
  std::vector<v1::Frame> to_rt_;
  std::int64_t now_ = 1000 * kMs;
  std::uint64_t seq_ = 0;
};

TEST_F(GatewayCoreTest, HelloThenLeaseThenTeleopIsForwarded) {
  EXPECT_TRUE(hello("a").has_welcome());
  EXPECT_TRUE(lease("a").lease_reply().held());
  to_rt_.clear();  // the lease change's CancelGoal
  const auto r = teleop("a", 0.4, 0.0, 0.5);
  EXPECT_TRUE(r.has_ok()) << r.DebugString();
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_TRUE(to_rt_[0].has_teleop());
  EXPECT_NE(to_rt_[0].teleop().sample_stamp_ns(), 0u);  // filled from the header
}

TEST_F(GatewayCoreTest, RequestsWithoutSessionOrLeaseAreRefused) {
  EXPECT_EQ(teleop("x", 0.4, 0, 0.5).error().code(), v1::Error::NO_SESSION);
  hello("x");
  EXPECT_EQ(teleop("x", 0.4, 0, 0.5).error().code(), v1::Error::NO_LEASE);
  v1::Frame reset;
  reset.mutable_reset();
  EXPECT_EQ(send("x", reset).error().code(), v1::Error::NO_LEASE);
  EXPECT_TRUE(to_rt_.empty());
  EXPECT_EQ(core_->client("x")->errors, 3u);
  // An e-stop needs no lease (its Ok waits for sai-rt's latch: EstopIsAcknowledged...).
  v1::Frame e;
  e.mutable_estop();
  EXPECT_EQ(send("x", e).body_case(), v1::Frame::BODY_NOT_SET);
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_TRUE(to_rt_[0].has_estop());
}

v1::Frame rt_state(bool latched, int arms = 1) {
  v1::Frame f;
  for (int i = 0; i < arms; ++i) {
    auto* a = f.mutable_robot_state()->add_arms();
    a->set_arm("arm");
    a->set_estop_latched(latched);
  }
  return f;
}

TEST_F(GatewayCoreTest, EstopIsAcknowledgedOnlyOnceRtShowsTheLatch) {
  hello("x");
  v1::Frame e;
  e.mutable_estop();
  EXPECT_EQ(send("x", e).body_case(), v1::Frame::BODY_NOT_SET);  // deferred
  std::vector<std::pair<std::string, v1::Frame>> replies;
  core_->tick(now_, to_rt_);
  core_->drain_replies(replies);
  EXPECT_TRUE(replies.empty());
  core_->on_rt_frame(rt_state(false), now_ + kMs);  // sai-rt has not latched yet
  core_->drain_replies(replies);
  EXPECT_TRUE(replies.empty());
  core_->on_rt_frame(rt_state(true), now_ + 2 * kMs);
  core_->drain_replies(replies);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].first, "x");
  EXPECT_TRUE(replies[0].second.has_ok());
  EXPECT_EQ(core_->pending_estops(), 0u);
}

TEST_F(GatewayCoreTest, EstopWithoutTheLatchIsAnErrorAfterTheTimeout) {
  hello("x");
  v1::Frame e;
  e.mutable_estop();
  send("x", e);
  core_->on_rt_frame(rt_state(false), now_);
  std::vector<std::pair<std::string, v1::Frame>> replies;
  core_->tick(now_ + 900 * kMs, to_rt_);
  core_->drain_replies(replies);
  EXPECT_TRUE(replies.empty());
  core_->tick(now_ + 1100 * kMs, to_rt_);  // estop_ack_timeout_ms = 1000
  core_->drain_replies(replies);
  ASSERT_EQ(replies.size(), 1u);
  ASSERT_TRUE(replies[0].second.has_error());
  EXPECT_EQ(replies[0].second.error().code(), v1::Error::RT_UNAVAILABLE);
  EXPECT_NE(replies[0].second.error().message().find("latch"), std::string::npos);
}

TEST_F(GatewayCoreTest, EveryLeaseChangeCancelsTheGoals) {
  auto cancels = [&] {
    int n = 0;
    for (const auto& f : to_rt_) n += f.has_cancel_goal() && f.cancel_goal().arm().empty();
    to_rt_.clear();
    return n;
  };
  hello("a");
  hello("b");
  lease("a");
  EXPECT_EQ(cancels(), 1);  // a new holder
  lease("a", v1::LeaseRequest::RENEW);
  EXPECT_EQ(cancels(), 0);  // the same holder
  EXPECT_TRUE(teleop("a", 0.4, 0, 0.5).has_ok());
  now_ += 1100 * kMs;
  core_->tick(now_, to_rt_);
  EXPECT_EQ(cancels(), 1);  // expiry
  lease("b");
  EXPECT_EQ(cancels(), 1);  // the next holder never inherits a's goal
  lease("b", v1::LeaseRequest::RELEASE);
  EXPECT_EQ(cancels(), 1);  // release
}

TEST_F(GatewayCoreTest, CancelGoalNeedsTheLeaseAndAKnownArm) {
  hello("a");
  v1::Frame c;
  c.mutable_cancel_goal()->set_arm("arm");
  EXPECT_EQ(send("a", c).error().code(), v1::Error::NO_LEASE);
  lease("a");
  to_rt_.clear();
  EXPECT_TRUE(send("a", c).has_ok());
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_EQ(to_rt_[0].cancel_goal().arm(), "arm");
  c.mutable_cancel_goal()->set_arm("nope");
  EXPECT_EQ(send("a", c).error().code(), v1::Error::UNKNOWN_ARM);
}

TEST_F(GatewayCoreTest, TareNeedsTheLeaseAndAKnownArm) {
  hello("a");
  v1::Frame t;
  t.mutable_tare()->set_arm("arm");
  EXPECT_EQ(send("a", t).error().code(), v1::Error::NO_LEASE);
  lease("a");
  to_rt_.clear();
  EXPECT_TRUE(send("a", t).has_ok());
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_EQ(to_rt_[0].tare().arm(), "arm");
  t.mutable_tare()->set_arm("nope");
  EXPECT_EQ(send("a", t).error().code(), v1::Error::UNKNOWN_ARM);
}

TEST_F(GatewayCoreTest, UnknownObstacleShapeIsRefused) {
  hello("a");
  lease("a");
  to_rt_.clear();
  v1::Frame f;
  auto* o = f.mutable_obstacles()->add_obstacles();
  o->set_shape(static_cast<v1::Obstacle::Shape>(7));
  o->mutable_size()->set_x(0.1);
  const auto r = send("a", f);
  ASSERT_TRUE(r.has_error());
  EXPECT_EQ(r.error().code(), v1::Error::OUT_OF_RANGE);
  EXPECT_NE(r.error().message().find("obstacles[0].shape = 7"), std::string::npos);
  EXPECT_TRUE(to_rt_.empty());
  o->set_shape(v1::Obstacle::CYLINDER);
  EXPECT_TRUE(send("a", f).has_ok());
}

TEST_F(GatewayCoreTest, RobotWithoutAWorkspaceBoxIsAConfigurationError) {
  host::GatewayConfig c;  // no workspace entries
  auto w = host::workspace_for(c, model_.name);
  ASSERT_FALSE(w.has_value());
  EXPECT_NE(w.error().message.find("no workspace box for robot 'jaco2'"), std::string::npos);
  // A core built anyway fails closed: no pose is inside an absent box.
  host::GatewayCore core(c, model_);
  std::vector<v1::Frame> to_rt;
  auto req = [&](v1::Frame f) {
    proto::stamp(f, "a", ++seq_);
    const auto s = proto::encode(f);
    now_ += kMs;
    return core.on_request("a", s.data(), s.size(), now_, to_rt);
  };
  v1::Frame h;
  h.mutable_hello()->set_client_name("a");
  h.mutable_hello()->set_role(v1::ROLE_OPERATOR);
  req(h);
  v1::Frame l;
  l.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
  req(l);
  v1::Frame g;
  g.mutable_goal()->set_arm("arm");
  g.mutable_goal()->mutable_pose()->mutable_position()->set_x(0.1);
  g.mutable_goal()->mutable_pose()->mutable_orientation()->set_w(1.0);
  EXPECT_EQ(req(g).error().code(), v1::Error::OUT_OF_RANGE);
}

TEST_F(GatewayCoreTest, LeaseConflictBetweenTwoOperators) {
  hello("a");
  hello("b");
  EXPECT_TRUE(lease("a").lease_reply().held());
  const auto r = lease("b");
  ASSERT_TRUE(r.has_error());
  EXPECT_EQ(r.error().code(), v1::Error::LEASE_HELD);
  EXPECT_NE(r.error().message().find("'a'"), std::string::npos);
  EXPECT_EQ(teleop("b", 0.4, 0, 0.5).error().code(), v1::Error::LEASE_HELD);
  EXPECT_TRUE(teleop("a", 0.4, 0, 0.5).has_ok());
  lease("a", v1::LeaseRequest::RELEASE);
  EXPECT_TRUE(lease("b").lease_reply().held());
  EXPECT_EQ(teleop("a", 0.4, 0, 0.5).error().code(), v1::Error::LEASE_HELD);
}

TEST_F(GatewayCoreTest, ObserverCannotTakeTheLease) {
  hello("o", v1::ROLE_OBSERVER);
  EXPECT_EQ(lease("o").error().code(), v1::Error::NOT_PERMITTED);
}

TEST_F(GatewayCoreTest, LeaseExpiresOnSilenceAndTheRobotIsHeld) {
  hello("a");
  lease("a");
  to_rt_.clear();
  now_ += 500 * kMs;
  core_->tick(now_, to_rt_);
  EXPECT_TRUE(to_rt_.empty());
  EXPECT_TRUE(teleop("a", 0.4, 0, 0.5).has_ok());  // renews
  to_rt_.clear();
  now_ += 1100 * kMs;
  core_->tick(now_, to_rt_);
  ASSERT_EQ(to_rt_.size(), 2u);
  EXPECT_TRUE(to_rt_[0].has_cancel_goal());
  EXPECT_TRUE(to_rt_[1].has_hold());
  EXPECT_FALSE(core_->lease_holder().has_value());
  EXPECT_EQ(core_->lease_expiries(), 1u);
  to_rt_.clear();
  EXPECT_EQ(teleop("a", 0.4, 0, 0.5).error().code(), v1::Error::NO_LEASE);
  EXPECT_TRUE(to_rt_.empty());
}

TEST_F(GatewayCoreTest, MalformedInputGetsErrorsAndCounters) {
  hello("a");
  lease("a");
  to_rt_.clear();
  std::mt19937 rng(3);
  int errors = 0;
  for (int i = 0; i < 200; ++i) {
    std::string junk(1 + rng() % 300, '\0');
    for (auto& c : junk) c = static_cast<char>(rng());
    now_ += kMs;
    const auto r = core_->on_request("a", junk.data(), junk.size(), now_, to_rt_);
    errors += r.has_error() ? 1 : 0;
  }
  EXPECT_GT(errors, 150);  // random bytes rarely parse as a valid versioned frame
  const std::string big(70000, 'z');
  now_ += kMs;
  EXPECT_EQ(core_->on_request("a", big.data(), big.size(), now_, to_rt_).error().code(),
            v1::Error::TOO_LARGE);
  EXPECT_EQ(teleop("a", std::nan(""), 0, 0.5).error().code(), v1::Error::NOT_FINITE);
  EXPECT_EQ(teleop("a", 0.4, 0, 0.5, "leftt").error().code(), v1::Error::UNKNOWN_ARM);
  EXPECT_EQ(teleop("a", 5.0, 0, 0.5).error().code(), v1::Error::OUT_OF_RANGE);
  v1::Frame j;
  j.mutable_jog()->set_arm("arm");
  j.mutable_jog()->add_velocity(0.1);
  EXPECT_EQ(send("a", j).error().code(), v1::Error::OUT_OF_RANGE);  // 1 value for 7 joints
  v1::Frame jv;
  jv.mutable_jog()->set_arm("arm");
  for (int k = 0; k < 7; ++k) jv.mutable_jog()->add_velocity(k == 0 ? 50.0 : 0.0);
  EXPECT_EQ(send("a", jv).error().code(), v1::Error::OUT_OF_RANGE);  // over the joint limit
  EXPECT_GT(core_->malformed(), 0u);
  EXPECT_GE(core_->client("a")->errors, static_cast<std::uint64_t>(errors) + 6);
  // Nothing bad was forwarded, and a good sample still goes through.
  for (const auto& f : to_rt_) EXPECT_FALSE(f.has_teleop() || f.has_jog()) << f.DebugString();
  EXPECT_TRUE(teleop("a", 0.4, 0, 0.5).has_ok());
}

TEST_F(GatewayCoreTest, TeleopRateIsLimitedPerArm) {
  hello("a");
  lease("a");
  int limited = 0;
  for (int i = 0; i < 2000; ++i) {  // 0.2 s at 10 kHz: 2 kHz x 0.2 s + 500 of burst pass
    v1::Frame f;
    f.mutable_teleop()->set_arm("arm");
    f.mutable_teleop()->mutable_pose()->mutable_position()->set_x(0.4);
    f.mutable_teleop()->mutable_pose()->mutable_position()->set_z(0.5);
    f.mutable_teleop()->mutable_pose()->mutable_orientation()->set_w(1.0);
    proto::stamp(f, "a", ++seq_);
    const auto s = proto::encode(f);
    now_ += 100000;  // 10 kHz, over the 2 kHz limit
    if (core_->on_request("a", s.data(), s.size(), now_, to_rt_).has_error()) ++limited;
  }
  EXPECT_GT(limited, 800);
  EXPECT_EQ(core_->client("a")->rate_limited, static_cast<std::uint64_t>(limited));
}

TEST_F(GatewayCoreTest, ParamsAndStatus) {
  hello("a");
  v1::Frame g;
  g.mutable_param_get()->set_name("lease_timeout_s");
  EXPECT_DOUBLE_EQ(send("a", g).param_value().value(), 1.0);
  g.mutable_param_get()->set_name("nope");
  EXPECT_EQ(send("a", g).error().code(), v1::Error::UNKNOWN_PARAM);
  lease("a");
  v1::Frame s;
  s.mutable_param_set()->set_name("lease_timeout_s");
  s.mutable_param_set()->set_value(1e6);
  EXPECT_EQ(send("a", s).error().code(), v1::Error::OUT_OF_RANGE);
  s.mutable_param_set()->set_value(2.0);
  EXPECT_DOUBLE_EQ(send("a", s).param_value().value(), 2.0);
  v1::Frame st;
  st.mutable_status_request();
  const auto r = send("a", st);
  ASSERT_TRUE(r.has_status());
  EXPECT_EQ(r.status().lease_holder(), "a");
  EXPECT_EQ(r.status().robot(), "jaco2");
}

}  // namespace

// Roles come from the key's allowlist folder, not from what hello says (issue 13 §2).
namespace {

class GatewayRoles : public GatewayCoreTest {
 protected:
  v1::Frame send_as(const std::string& id, const host::PeerCredentials& peer, v1::Frame f) {
    proto::stamp(f, id, ++seq_);
    const auto s = proto::encode(f);
    now_ += kMs;
    return core_->on_request(id, peer, s.data(), s.size(), now_, to_rt_);
  }
  v1::Frame hello_as(const std::string& id, const host::PeerCredentials& peer, v1::Role role) {
    v1::Frame f;
    f.mutable_hello()->set_client_name(id);
    f.mutable_hello()->set_role(role);
    return send_as(id, peer, f);
  }
  v1::Frame lease_as(const std::string& id, const host::PeerCredentials& peer) {
    v1::Frame f;
    f.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
    return send_as(id, peer, f);
  }
  const host::PeerCredentials op_key_{"OPERATORKEY", v1::ROLE_OPERATOR};
  const host::PeerCredentials obs_key_{"OBSERVERKEY", v1::ROLE_OBSERVER};
};

TEST_F(GatewayRoles, ObserverKeyCannotClaimTheOperatorRole) {
  const auto r = hello_as("bob", obs_key_, v1::ROLE_OPERATOR);
  ASSERT_TRUE(r.has_error()) << r.DebugString();
  EXPECT_EQ(r.error().code(), v1::Error::NOT_PERMITTED);
  EXPECT_NE(r.error().message().find("observers"), std::string::npos) << r.error().message();
  // As an observer it gets a session and may watch, but no operator action goes through.
  EXPECT_TRUE(hello_as("bob", obs_key_, v1::ROLE_OBSERVER).has_welcome());
  v1::Frame st;
  st.mutable_status_request();
  EXPECT_TRUE(send_as("bob", obs_key_, st).has_status());
  EXPECT_EQ(lease_as("bob", obs_key_).error().code(), v1::Error::NOT_PERMITTED);
  v1::Frame reset;
  reset.mutable_reset();
  EXPECT_EQ(send_as("bob", obs_key_, reset).error().code(), v1::Error::NOT_PERMITTED);
  EXPECT_TRUE(to_rt_.empty());
  // An operator key may do both.
  EXPECT_TRUE(hello_as("alice", op_key_, v1::ROLE_OPERATOR).has_welcome());
  EXPECT_TRUE(lease_as("alice", op_key_).lease_reply().held());
}

TEST_F(GatewayRoles, SessionIsBoundToTheKeyThatOpenedIt) {
  ASSERT_TRUE(hello_as("id-1", op_key_, v1::ROLE_OPERATOR).has_welcome());
  ASSERT_TRUE(lease_as("id-1", op_key_).lease_reply().held());
  // Another key arrives on the same routing id (a client that chose ZMQ_ROUTING_ID): it does
  // not inherit the operator session or its lease.
  v1::Frame goal;
  goal.mutable_goal()->set_arm("arm");
  goal.mutable_goal()->mutable_pose()->mutable_position()->set_x(0.4);
  goal.mutable_goal()->mutable_pose()->mutable_position()->set_z(0.5);
  goal.mutable_goal()->mutable_pose()->mutable_orientation()->set_w(1);
  to_rt_.clear();
  const auto r = send_as("id-1", obs_key_, goal);
  ASSERT_TRUE(r.has_error()) << r.DebugString();
  EXPECT_EQ(r.error().code(), v1::Error::NO_SESSION);
  EXPECT_FALSE(core_->lease_holder().has_value());
  // The robot was held when the lease went with the old session; no goal went out.
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_TRUE(to_rt_[0].has_hold());
}

}  // namespace
