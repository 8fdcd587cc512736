// The gateway's MODE_SHARED without sockets (issue 5 §3): a held-out letter streamed as teleop
// samples in a world plane, a dropout (no samples for longer than the lease timeout), the skill
// keeps drawing the letter, the hand-back ramps alpha back to the operator; the skill frame, bad
// set_mode requests and the lease extension.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "host/gateway/gateway_core.hpp"
#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm_io.hpp"
#include "host/skill/skill_config.hpp"
#include "host/skill/skill_cpd.hpp"
#include "support/data.hpp"

namespace {

using namespace sai;
namespace sk = sai::host::skill;

constexpr std::int64_t kMs = 1000000;
const char* kLetters[] = {"A", "C", "L", "S", "W"};

std::filesystem::path letters_dir() { return sai::test::letters_dir(); }

struct TempDir {
  std::filesystem::path path;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// Models of a few letters (all demos but the last two), once per test binary.
const std::filesystem::path& models_dir() {
  static const TempDir dir{[] {
    const auto d = std::filesystem::temp_directory_path() /
                   ("sai-shared-models-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    const auto cfg = sk::default_skill_config();
    for (const char* l : kLetters) {
      auto demos = sk::load_demos_csv(letters_dir() / (std::string(l) + ".csv"));
      EXPECT_TRUE(demos.has_value());
      auto train = sk::select_demos(*demos, "first:-2");
      auto m = sk::train_hsmm(l, *train, cfg.sample_period_s, cfg.hsmm);
      EXPECT_TRUE(m.has_value()) << m.error().message;
      EXPECT_TRUE(sk::save_hsmm(*m, d / (std::string(l) + ".hsmm.yaml")).has_value());
    }
    return d;
  }()};
  return dir.path;
}

sk::Trajectory held_out(const std::string& letter) {
  auto demos = sk::load_demos_csv(letters_dir() / (letter + ".csv"));
  EXPECT_TRUE(demos.has_value());
  return demos->back();
}

class SharedModeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Without the letters the fixture's models cannot be trained: one clear failure per test.
    for (const char* l : kLetters) SAI_REQUIRE_DATA(letters_dir() / (std::string(l) + ".csv"));
    auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    ASSERT_TRUE(m.has_value()) << m.error().message;
    model_ = *m;
    auto c = host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
    ASSERT_TRUE(c.has_value()) << c.error().message;
    config_ = *c;
    core_ = std::make_unique<host::GatewayCore>(config_, model_);
    host::SharedModeOptions so;
    so.models_dir = models_dir();
    so.config = config_.shared;
    auto sm = host::SharedMode::create(so);
    ASSERT_TRUE(sm.has_value()) << sm.error().message;
    core_->enable_shared(std::move(*sm));
    arm_ = model_.arms.front().name;
  }
  v1::Frame send(v1::Frame f) {
    proto::stamp(f, "op", ++seq_);
    const auto s = proto::encode(f);
    return core_->on_request("op", s.data(), s.size(), now_, to_rt_);
  }
  void connect() {
    v1::Frame h;
    h.mutable_hello()->set_client_name("op");
    h.mutable_hello()->set_role(v1::ROLE_OPERATOR);
    ASSERT_TRUE(send(h).has_welcome());
    v1::Frame l;
    l.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
    ASSERT_TRUE(send(l).lease_reply().held());
    to_rt_.clear();  // the lease change's CancelGoal
  }
  v1::Frame set_shared(const std::string& plane = "yz", double scale = 0.01, bool origin = true) {
    v1::Frame f;
    auto* m = f.mutable_set_mode();
    m->set_mode(v1::MODE_SHARED);
    m->set_arm(arm_);
    if (origin) {
      m->mutable_skill_origin()->set_x(origin_.x());
      m->mutable_skill_origin()->set_y(origin_.y());
      m->mutable_skill_origin()->set_z(origin_.z());
    }
    m->set_plane(plane);
    m->set_scale(scale);
    return send(f);
  }
  // Letter point (cm) -> world (m) on the yz plane through origin_.
  Eigen::Vector3d world(const Eigen::Vector2d& p) const {
    return origin_ + 0.01 * Eigen::Vector3d(0.0, p.x(), p.y());
  }
  v1::Frame teleop(const Eigen::Vector3d& w) {
    v1::Frame f;
    auto* t = f.mutable_teleop();
    t->set_arm(arm_);
    t->mutable_pose()->mutable_position()->set_x(w.x());
    t->mutable_pose()->mutable_position()->set_y(w.y());
    t->mutable_pose()->mutable_position()->set_z(w.z());
    t->mutable_pose()->mutable_orientation()->set_w(1.0);
    t->set_sample_stamp_ns(static_cast<std::uint64_t>(now_));
    return send(f);
  }
  // Advances 10 ms in 2 ms gateway ticks, collecting the goals sent to sai-rt.
  void advance_10ms() {
    for (int i = 0; i < 5; ++i) {
      now_ += 2 * kMs;
      core_->tick(now_, to_rt_);
      for (auto& f : to_rt_) {
        if (f.has_teleop()) {
          const auto& p = f.teleop().pose().position();
          goals_.push_back({Eigen::Vector3d(p.x(), p.y(), p.z()), now_});
        } else if (f.has_hold()) {
          ++holds_;
        }
      }
      to_rt_.clear();
      std::vector<v1::Frame> ops;
      core_->drain_telemetry(ops);
      for (auto& f : ops) {
        if (f.has_skill_status()) statuses_.push_back(f.skill_status());
      }
    }
  }
  struct SentGoal {
    Eigen::Vector3d p;
    std::int64_t t;
  };
  robot::RobotModel model_;
  host::GatewayConfig config_;
  std::unique_ptr<host::GatewayCore> core_;
  std::string arm_;
  Eigen::Vector3d origin_{0.45, 0.05, 0.6};
  std::vector<v1::Frame> to_rt_;
  std::vector<SentGoal> goals_;
  std::vector<v1::SkillStatus> statuses_;
  int holds_ = 0;
  std::int64_t now_ = 1000 * kMs;
  std::uint64_t seq_ = 0;
};

TEST_F(SharedModeTest, DropoutKeepsDrawingTheLetterAndHandsBackSmoothly) {
  connect();
  const auto r = set_shared();
  ASSERT_TRUE(r.has_ok()) << r.DebugString();
  to_rt_.clear();
  const sk::Trajectory letter = held_out("S");
  const int n = static_cast<int>(letter.rows());
  const int drop_at = static_cast<int>(0.4 * n);
  const int drop_for = 102;  // 1.02 s: longer than the 1 s lease timeout
  std::size_t goals_before_drop = 0;
  std::size_t goals_at_reconnect = 0;
  for (int i = 0; i < n; ++i) {
    const bool dropped = i >= drop_at && i < drop_at + drop_for;
    if (i == drop_at) goals_before_drop = goals_.size();
    if (i == drop_at + drop_for) goals_at_reconnect = goals_.size();
    if (!dropped) {
      const auto rep = teleop(world(letter.row(i).transpose()));
      ASSERT_TRUE(rep.has_ok()) << "sample " << i << ": " << rep.DebugString();
    }
    advance_10ms();
  }
  // The operator rests at the letter's end for 1.5 s: hand-back and direct again.
  for (int i = 0; i < 150; ++i) {
    ASSERT_TRUE(teleop(world(letter.row(n - 1).transpose())).has_ok());
    advance_10ms();
  }
  ASSERT_GT(goals_.size(), goals_at_reconnect);
  EXPECT_EQ(holds_, 0) << "the lease must not expire while the skill drives";

  // Modes seen: direct -> skill -> takeover -> direct.
  std::vector<std::string> modes;
  for (const auto& s : statuses_) {
    if (modes.empty() || modes.back() != s.mode()) modes.push_back(s.mode());
  }
  std::string seen;
  for (const auto& m : modes) seen += m + " ";
  ASSERT_GE(modes.size(), 3u) << seen << " last error: " << statuses_.back().last_error();
  EXPECT_EQ(modes.front(), "direct");
  EXPECT_NE(std::find(modes.begin(), modes.end(), "skill"), modes.end());
  EXPECT_EQ(modes.back(), "direct");
  const auto last = statuses_.back();
  EXPECT_EQ(last.dropouts(), 1u);
  EXPECT_EQ(last.reconnections(), 1u);
  bool saw_skill = false;
  for (const auto& s : statuses_) {
    if (s.mode() == "skill") {
      EXPECT_EQ(s.skill(), "S");
      saw_skill = true;
    }
  }
  EXPECT_TRUE(saw_skill);
  EXPECT_GT(last.switch_latency_us(), 0.0);
  EXPECT_GT(last.switch_step_max(), 0.0);
  EXPECT_LE(last.switch_step_max(), 0.6 + 1e-9) << "cm, Delta_d";

  // During the dropout the goals move along the letter (not a hold) and stay on it; the
  // goals stay in the yz plane through the origin.
  sk::Trajectory path(n, 2);
  for (int i = 0; i < n; ++i) path.row(i) = letter.row(i);
  double travel = 0.0, worst = 0.0, step_max = 0.0, mean = 0.0;
  int counted = 0;
  for (std::size_t k = goals_before_drop; k < goals_at_reconnect; ++k) {
    const Eigen::Vector3d& g = goals_[k].p;
    ASSERT_TRUE(g.allFinite());
    EXPECT_NEAR(g.x(), origin_.x(), 1e-9);
    const Eigen::VectorXd s =
        Eigen::Vector2d((g.y() - origin_.y()) / 0.01, (g.z() - origin_.z()) / 0.01);
    const double d = sk::distance_to_polyline(s, path);
    worst = std::max(worst, d);
    mean += d;
    ++counted;
    if (k > goals_before_drop) travel += (g - goals_[k - 1].p).norm();
  }
  // Goal steps from the switch through the hand-back: at most Delta_d (0.6 cm) plus a margin.
  for (std::size_t k = goals_before_drop + 1; k < std::min(goals_.size(), goals_at_reconnect + 15);
       ++k) {
    step_max = std::max(step_max, (goals_[k].p - goals_[k - 1].p).norm());
  }
  EXPECT_GT(travel, 0.05) << "the robot must keep drawing during the dropout";
  // The skill predicts the learned S, registered onto the operator's first 40 %; this operator's
  // S (never seen in training) differs from it by a few cm towards its end.
  ASSERT_GT(counted, 0);
  EXPECT_LT(mean / counted, 2.0) << "cm off the operator's letter during the dropout (mean)";
  EXPECT_LT(worst, 4.0) << "cm off the operator's letter during the dropout (worst)";
  EXPECT_LT(step_max, 0.012) << "largest goal step around the switch [m]";
}

TEST_F(SharedModeTest, SilentOperatorWithoutARecognisedSkillHoldsAndTheLeaseExpires) {
  connect();
  ASSERT_TRUE(set_shared().has_ok());
  // Two samples: nothing recognised; then silence.
  teleop(world({0, 0}));
  advance_10ms();
  teleop(world({0.1, 0}));
  for (int i = 0; i < 200; ++i) advance_10ms();  // 2 s
  EXPECT_GE(holds_, 1) << "lease expiry holds the robot";
  EXPECT_FALSE(core_->shared()->active());
  for (const auto& g : goals_) EXPECT_TRUE(g.p.allFinite());
}

TEST_F(SharedModeTest, BadSetModeRequestsAreRefused) {
  connect();
  EXPECT_EQ(set_shared("xx").error().code(), v1::Error::OUT_OF_RANGE);
  EXPECT_EQ(set_shared("xyz").error().code(), v1::Error::OUT_OF_RANGE);  // 2D skills
  EXPECT_EQ(set_shared("yq").error().code(), v1::Error::OUT_OF_RANGE);
  EXPECT_EQ(set_shared("yz", -1.0).error().code(), v1::Error::OUT_OF_RANGE);
  // No origin and no robot state yet: nothing to anchor the frame on.
  EXPECT_EQ(set_shared("yz", 0.01, false).error().code(), v1::Error::RT_UNAVAILABLE);
  v1::Frame f;
  f.mutable_set_mode()->set_mode(v1::MODE_SHARED);
  f.mutable_set_mode()->set_arm("nope");
  EXPECT_EQ(send(f).error().code(), v1::Error::UNKNOWN_ARM);
  f.mutable_set_mode()->set_mode(v1::MODE_AUTONOMOUS);
  EXPECT_EQ(send(f).error().code(), v1::Error::UNSUPPORTED);
  EXPECT_FALSE(core_->shared()->active());
  EXPECT_TRUE(to_rt_.empty());
}

// skill_origin passes the same workspace box as operator goals (issue 13 §1).
TEST_F(SharedModeTest, SkillOriginOutsideTheWorkspaceIsRefused) {
  connect();
  origin_ = {0.45, 2.5, 0.6};  // jaco2's box is y in [-0.9, 0.9]
  const auto r = set_shared();
  ASSERT_TRUE(r.has_error());
  EXPECT_EQ(r.error().code(), v1::Error::OUT_OF_RANGE);
  EXPECT_NE(r.error().message().find("skill_origin"), std::string::npos) << r.error().message();
  EXPECT_FALSE(core_->shared()->active());
  EXPECT_TRUE(to_rt_.empty());
}

TEST_F(SharedModeTest, NonFiniteSamplesNeverReachArbitration) {
  connect();
  ASSERT_TRUE(set_shared().has_ok());
  const auto r = teleop({std::nan(""), 0.0, 0.5});
  EXPECT_EQ(r.error().code(), v1::Error::NOT_FINITE);
  EXPECT_EQ(core_->shared()->arbitrator().operator_path().rows(), 0);
}

TEST_F(SharedModeTest, DirectModeEndsSharedAndForwardsSamplesAgain) {
  connect();
  ASSERT_TRUE(set_shared().has_ok());
  teleop(world({1, 1}));
  advance_10ms();
  to_rt_.clear();
  v1::Frame f;
  f.mutable_set_mode()->set_mode(v1::MODE_DIRECT);
  ASSERT_TRUE(send(f).has_ok());
  EXPECT_FALSE(core_->shared()->active());
  to_rt_.clear();
  ASSERT_TRUE(teleop(world({1, 1})).has_ok());
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_TRUE(to_rt_[0].has_teleop());
}

TEST(SharedMode, GatewayWithoutSkillsRefusesSharedMode) {
  auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  ASSERT_TRUE(m.has_value());
  auto c = host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
  ASSERT_TRUE(c.has_value());
  host::GatewayCore core(*c, *m);
  std::vector<v1::Frame> to_rt;
  auto req = [&](v1::Frame f) {
    proto::stamp(f, "op", 1);
    const auto s = proto::encode(f);
    return core.on_request("op", s.data(), s.size(), 1000 * kMs, to_rt);
  };
  v1::Frame h;
  h.mutable_hello()->set_client_name("op");
  h.mutable_hello()->set_role(v1::ROLE_OPERATOR);
  req(h);
  v1::Frame l;
  l.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
  req(l);
  v1::Frame f;
  f.mutable_set_mode()->set_mode(v1::MODE_SHARED);
  const auto r = req(f);
  ASSERT_TRUE(r.has_error());
  EXPECT_EQ(r.error().code(), v1::Error::UNSUPPORTED);
  EXPECT_NE(r.error().message().find("--skills"), std::string::npos);
}

TEST(SharedMode, SkillFrameRoundTripAndErrors) {
  auto f = host::make_skill_frame("zx", {0.1, 0.2, 0.3}, 0.02, 2);
  ASSERT_TRUE(f.has_value()) << f.error().message;
  const Eigen::Vector3d w(0.5, -0.4, 0.9);
  const Eigen::VectorXd s = f->to_skill(w);
  EXPECT_NEAR(s(0), (0.9 - 0.3) / 0.02, 1e-12);
  EXPECT_NEAR(s(1), (0.5 - 0.1) / 0.02, 1e-12);
  EXPECT_LT((f->to_world(s, w) - w).norm(), 1e-12);
  // Off-plane coordinate from the reference.
  EXPECT_NEAR(f->to_world(s, {0, 7.0, 0}).y(), 7.0, 1e-12);
  auto f3 = host::make_skill_frame("xyz", {0, 0, 0}, 0.01, 3);
  ASSERT_TRUE(f3.has_value());
  EXPECT_LT((f3->to_world(f3->to_skill(w), w) - w).norm(), 1e-12);
  EXPECT_FALSE(host::make_skill_frame("xy", {0, 0, 0}, 0.01, 3).has_value());
  EXPECT_FALSE(host::make_skill_frame("xyy", {0, 0, 0}, 0.01, 3).has_value());
  EXPECT_FALSE(host::make_skill_frame("yz", {std::nan(""), 0, 0}, 0.01, 2).has_value());
  EXPECT_FALSE(host::make_skill_frame("yz", {0, 0, 0}, 0.0, 2).has_value());
}

TEST(SharedMode, MissingOrBrokenModelsGiveClearErrors) {
  host::SharedModeOptions so;
  so.models_dir = "/nonexistent/skills";
  auto r = host::SharedMode::create(so);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("/nonexistent/skills"), std::string::npos);
  const auto empty =
      std::filesystem::temp_directory_path() / ("sai-empty-" + std::to_string(::getpid()));
  std::filesystem::create_directories(empty);
  so.models_dir = empty;
  r = host::SharedMode::create(so);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find(empty.string()), std::string::npos) << r.error().message;
  { std::ofstream(empty / "X.hsmm.yaml") << "name: X\nstates: [1, 2\n"; }
  r = host::SharedMode::create(so);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("X.hsmm.yaml"), std::string::npos) << r.error().message;
  std::filesystem::remove_all(empty);
}

}  // namespace
