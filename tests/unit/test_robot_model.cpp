// sai::robot::load_robot and sai::config::Node: the committed robot models (Tables 4.1, 4.6,
// 4.7), capsule placement checked by FK, the generated URDF files, and readable errors for
// malformed files.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "shared/config/yaml_util.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::robot {
namespace {

using kinematics::ChainState;
const std::string kRobots = std::string(SAI_CONFIG_DIR) + "/robots/";
constexpr double kPi = std::numbers::pi;

RobotModel load(const std::string& file) {
  auto m = load_robot(kRobots + file);
  if (!m) {
    ADD_FAILURE() << m.error().message;
    std::abort();
  }
  return std::move(*m);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double dist_to_line(const Eigen::Vector3d& p, const Eigen::Vector3d& o, const Eigen::Vector3d& z) {
  return (p - o - z.dot(p - o) * z).norm();
}

// ---- config::Node ---------------------------------------------------------------------------

TEST(YamlUtil, NumbersIncludingMultiplesOfPi) {
  auto root = config::Node::load_string(
      "a: pi\nb: -pi/2\nc: 2*pi\nd: pi/4\ne: 3*pi/2\nf: 1.5e-3\ng: '-0.5*pi'\nh: +2\n", "t.yaml");
  ASSERT_TRUE(root);
  const std::pair<const char*, double> expected[] = {
      {"a", kPi},         {"b", -kPi / 2}, {"c", 2 * kPi},    {"d", kPi / 4},
      {"e", 3 * kPi / 2}, {"f", 1.5e-3},   {"g", -0.5 * kPi}, {"h", 2.0}};
  for (const auto& [key, value] : expected) {
    auto v = root->required_double(key);
    ASSERT_TRUE(v) << v.error().message;
    EXPECT_DOUBLE_EQ(*v, value) << key;
  }
}

TEST(YamlUtil, RejectsNonNumbersWithFilePathAndLine) {
  auto root = config::Node::load_string(
      "x:\n  y: abc\n  n: .nan\n  m: nan\n  i: .inf\n  l: [1, 2]\n  p: 2pi\n  q: pi/0\n  e:\n",
      "cfg.yaml");
  ASSERT_TRUE(root);
  auto x = root->child("x");
  ASSERT_TRUE(x);
  auto y = x->required_double("y");
  ASSERT_FALSE(y);
  EXPECT_EQ(y.error().message,
            "cfg.yaml: x.y: expected a finite number (or a multiple of pi such as '-pi/2'), got "
            "'abc' (line 2)");
  for (const char* key : {"n", "m", "i", "l", "p", "q", "e"}) {
    auto v = x->required_double(key);
    ASSERT_FALSE(v) << key;
    EXPECT_NE(v.error().message.find(std::string("cfg.yaml: x.") + key + ": expected a finite"),
              std::string::npos)
        << v.error().message;
  }
  auto missing = x->required_double("zz");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("cfg.yaml: x: missing required field 'zz'"),
            std::string::npos);
  auto i = x->required_int("y");
  ASSERT_FALSE(i);
  EXPECT_NE(i.error().message.find("expected an integer, got 'abc'"), std::string::npos);
  auto syntax = config::Node::load_string("a: [1, 2\nb: 3\n", "broken.yaml");
  ASSERT_FALSE(syntax);
  EXPECT_EQ(syntax.error().code, ErrorCode::kParse);
  EXPECT_NE(syntax.error().message.find("broken.yaml: YAML syntax error at line"),
            std::string::npos)
      << syntax.error().message;
}

// ---- committed models -----------------------------------------------------------------------

TEST(RobotModel, Jaco2MatchesTable41) {
  const RobotModel m = load("jaco2.yaml");
  ASSERT_EQ(m.arms.size(), 1u);
  const ArmModel& arm = m.arms[0];
  ASSERT_EQ(arm.chain.dof(), 7);
  // Table 4.1 rows as Rz(theta) Tz(d) Tx(a) Rx(alpha).
  const double table[7][4] = {{kPi, -0.2755, 0, kPi / 2}, {0, 0, 0, kPi / 2},
                              {0, -0.41, 0, kPi / 2},     {0, -0.0098, 0, kPi / 2},
                              {0, -0.3111, 0, kPi / 2},   {kPi, 0, 0, -kPi / 2},
                              {kPi / 2, -0.2638, 0, kPi}};
  for (int i = 0; i < 7; ++i) {
    const auto& r = table[i];
    const Eigen::Isometry3d expect =
        Eigen::AngleAxisd(r[0], Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(0, 0, r[1]) *
        Eigen::Translation3d(r[2], 0, 0) * Eigen::AngleAxisd(r[3], Eigen::Vector3d::UnitX());
    EXPECT_LT((arm.chain.joint(i).post.matrix() - expect.matrix()).norm(), 1e-15) << i;
    EXPECT_TRUE(arm.chain.joint(i).pre.matrix().isIdentity(0.0));
  }
  for (int i = 0; i < 7; ++i) {
    const JointLimits& l = arm.limits[static_cast<size_t>(i)];
    EXPECT_TRUE(l.continuous);
    EXPECT_NEAR(l.vel_max, (i < 4 ? 36.0 : 48.0) * kPi / 180.0, 1e-15);
    EXPECT_GT(l.acc_max, 0);
    EXPECT_GT(l.jerk_max, 0);
  }
  EXPECT_EQ(arm.capsules.size(), 3u);
  ASSERT_TRUE(m.ft_sensor.has_value());
  EXPECT_EQ(m.ft_sensor->link, 7);
  EXPECT_EQ(m.servo.ft_filter_order, 2);
  EXPECT_DOUBLE_EQ(m.servo.ft_cutoff_hz, 1.0);
  EXPECT_DOUBLE_EQ(m.servo.ft_sample_hz, 100.0);
  ASSERT_TRUE(arm.urdf.has_value());
  EXPECT_EQ(arm.urdf->filename(), "jaco2.urdf");
  // Standing up: the candle pose (q2 = q4 = q6 = pi) puts the TCP 1.26 m above the base.
  ChainState s;
  arm.chain.forward(std::vector<double>{0, kPi, 0, kPi, 0, kPi, 0}, s);
  EXPECT_NEAR(s.ee.translation().z(), 0.2755 + 0.41 + 0.3111 + 0.2638, 1e-12);
  EXPECT_NEAR(s.ee.linear()(2, 2), 1.0, 1e-12);  // tool z points up, out of the hand
  // F/T sensor at the flange, 0.16 m (Table 3.2) behind the TCP.
  const Eigen::Isometry3d ft = s.link[7] * m.ft_sensor->pose_in_link;
  EXPECT_NEAR((s.ee.translation() - ft.translation()).norm(), 0.16, 1e-12);
}

TEST(RobotModel, PandaMatchesTables46And47) {
  const RobotModel m = load("panda.yaml");
  const ArmModel& arm = m.arms[0];
  ASSERT_EQ(arm.chain.dof(), 7);
  const double qmax[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double qmin[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double vmax[7] = {2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100};
  const double amax[7] = {15, 7.5, 10, 12.5, 15, 20, 20};
  for (size_t i = 0; i < 7; ++i) {
    const JointLimits& l = arm.limits[i];
    EXPECT_FALSE(l.continuous);
    EXPECT_EQ(l.pos_max, qmax[i]);
    EXPECT_EQ(l.pos_min, qmin[i]);
    EXPECT_EQ(l.vel_max, vmax[i]);
    EXPECT_EQ(l.acc_max, amax[i]);
    EXPECT_EQ(l.jerk_max, 7500.0);
  }
  EXPECT_EQ(arm.bodies().size(), 5u);  // capsule model (arm.capsules adds the fine-only wrist)
  // Franka's zero pose: flange at (0.088, 0, 0.926), pointing down; home is within limits.
  ChainState s;
  arm.chain.forward(std::vector<double>(7, 0.0), s);
  EXPECT_LT((s.link[7].translation() - Eigen::Vector3d(0.088, 0, 0.926)).norm(), 1e-12);
  EXPECT_NEAR(s.link[7].linear()(2, 2), -1.0, 1e-12);
  EXPECT_NEAR((s.ee.translation() - s.link[7].translation()).norm(), 0.1034, 1e-12);
  EXPECT_EQ(arm.home, (std::vector<double>{0, -0.785, 0, -2.356, 0, 1.571, 0.785}));
  EXPECT_FALSE(m.ft_sensor.has_value());
}

TEST(RobotModel, MovoHasTwoJaco2ArmsAndTorsoBoxes) {
  const RobotModel m = load("movo.yaml");
  const RobotModel jaco = load("jaco2.yaml");
  ASSERT_EQ(m.arms.size(), 2u);
  EXPECT_EQ(m.arm_index("left"), 0);
  EXPECT_EQ(m.arm_index("right"), 1);
  EXPECT_EQ(m.arm_index("middle"), -1);
  EXPECT_EQ(m.total_dof(), 14);
  EXPECT_EQ(m.static_boxes.size(), 3u);
  ASSERT_TRUE(m.ft_sensor.has_value());
  EXPECT_EQ(m.ft_sensor->arm, 1);
  const ArmModel& ref = jaco.arms[0];
  for (const ArmModel& arm : m.arms) {
    ASSERT_EQ(arm.chain.dof(), 7);
    EXPECT_EQ(arm.capsules.size(), ref.capsules.size());
    ASSERT_TRUE(arm.urdf.has_value());
    EXPECT_EQ(*arm.urdf, *ref.urdf);
    for (int i = 0; i < 7; ++i) {
      EXPECT_EQ(arm.chain.joint(i).post.matrix(), ref.chain.joint(i).post.matrix());
    }
  }
  // Mirror-image mounts: the shoulders sit left (+y) and right (-y) of the torso at one height.
  ChainState l;
  ChainState r;
  m.arms[0].chain.forward(m.arms[0].home, l);
  m.arms[1].chain.forward(m.arms[1].home, r);
  EXPECT_GT(l.link[1].translation().y(), 0.3);
  EXPECT_LT(r.link[1].translation().y(), -0.3);
  EXPECT_NEAR(l.link[1].translation().z(), r.link[1].translation().z(), 1e-12);
  // At home no capsule touches the platform's own boxes.
  for (const ArmModel& arm : m.arms) {
    ChainState s;
    arm.chain.forward(arm.home, s);
    for (const Capsule& c : arm.capsules) {
      for (int k = 0; k <= 20; ++k) {
        const Eigen::Vector3d p =
            s.link[static_cast<size_t>(c.link)] * (c.p0 + (c.p1 - c.p0) * (k / 20.0));
        for (const Box& b : m.static_boxes) {
          const Eigen::Vector3d local = b.pose.inverse() * p;
          const double d = (local.cwiseAbs() - 0.5 * b.size).cwiseMax(0.0).norm();
          EXPECT_GT(d, c.radius) << arm.name << " " << c.name << " vs " << b.name;
        }
      }
    }
  }
}

const Capsule& capsule(const ArmModel& arm, const std::string& name) {
  for (const Capsule& c : arm.capsules) {
    if (c.name == name) return c;
  }
  ADD_FAILURE() << "no capsule " << name;
  std::abort();
}

// Capsule endpoints (in their link frames) land on the joint centres / axes the YAML comments
// promise, at any configuration: the capsules follow the links.
TEST(RobotModel, CapsulesSitOnTheirLinks) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  const RobotModel jm = load("jaco2.yaml");
  const RobotModel pm = load("panda.yaml");
  const ArmModel& jaco = jm.arms[0];
  const ArmModel& panda = pm.arms[0];
  ChainState s;
  auto world = [&](const ArmModel& arm, const std::string& name, bool second) {
    const Capsule& c = capsule(arm, name);
    return Eigen::Vector3d(s.link[static_cast<size_t>(c.link)] * (second ? c.p1 : c.p0));
  };
  for (int n = 0; n < 500; ++n) {
    std::vector<double> q(7);
    for (double& x : q) x = u(rng);
    jaco.chain.forward(q, s);
    // Shoulder -> elbow, elbow -> wrist centre, wrist centre -> along joint 7 towards the TCP.
    EXPECT_LT((world(jaco, "upper_arm", false) - s.link[1].translation()).norm(), 1e-12);
    EXPECT_LT((world(jaco, "upper_arm", true) - s.link[3].translation()).norm(), 1e-12);
    EXPECT_LT((world(jaco, "forearm", false) - s.link[4].translation()).norm(), 1e-12);
    EXPECT_LT((world(jaco, "forearm", true) - s.link[5].translation()).norm(), 1e-12);
    EXPECT_LT((world(jaco, "wrist_hand", false) - s.link[6].translation()).norm(), 1e-12);
    const Eigen::Vector3d hand = world(jaco, "wrist_hand", true);
    EXPECT_LT(dist_to_line(hand, s.origin_world[6], s.axis_world[6]), 1e-12);
    EXPECT_NEAR((hand - s.ee.translation()).norm(), 0.04, 1e-12);

    for (size_t i = 0; i < 7; ++i) {
      q[i] = std::uniform_real_distribution<double>(panda.limits[i].pos_min,
                                                    panda.limits[i].pos_max)(rng);
    }
    panda.chain.forward(q, s);
    EXPECT_LT((world(panda, "link1", true) - s.link[1].translation()).norm(), 1e-12);
    EXPECT_LT(dist_to_line(world(panda, "link1", false), s.origin_world[0], s.axis_world[0]),
              1e-12);
    EXPECT_NEAR(world(panda, "link1", false).z(), 0.14, 1e-12);  // top of the fixed base
    EXPECT_LT((world(panda, "upper_arm", false) - s.link[2].translation()).norm(), 1e-12);
    EXPECT_LT((world(panda, "upper_arm", true) - s.link[3].translation()).norm(), 1e-12);
    EXPECT_LT((world(panda, "elbow", false) - s.link[4].translation()).norm(), 1e-12);
    EXPECT_LT(dist_to_line(world(panda, "elbow", true), s.origin_world[4], s.axis_world[4]), 1e-12);
    EXPECT_LT((world(panda, "elbow", true) - world(panda, "forearm", false)).norm(), 1e-12);
    EXPECT_LT((world(panda, "forearm", true) - s.link[5].translation()).norm(), 1e-12);
    EXPECT_LT((world(panda, "wrist_hand", false) - s.origin_world[6]).norm(), 1e-12);
    EXPECT_LT(dist_to_line(world(panda, "wrist_hand", true), s.origin_world[6], s.axis_world[6]),
              1e-12);
  }
}

// config/robots/urdf/*.urdf are generated from the YAML; they must not drift.
// SAI_REGENERATE_URDF=1 rewrites them.
TEST(RobotModel, CommittedUrdfMatchesYaml) {
  for (const char* name : {"jaco2", "panda"}) {
    const RobotModel m = load(std::string(name) + ".yaml");
    const ArmModel& arm = m.arms[0];
    ASSERT_TRUE(arm.urdf.has_value());
    const std::string text = urdf_text(arm, name);
    if (std::getenv("SAI_REGENERATE_URDF") != nullptr) {
      ASSERT_TRUE(write_urdf(arm, name, *arm.urdf));
    }
    EXPECT_EQ(read_file(arm.urdf->string()), text)
        << arm.urdf->string() << " is stale: run the test with SAI_REGENERATE_URDF=1";
    // And it parses as a URDF with the same number of joints.
    auto chain = kinematics::Chain::from_urdf_string(text, "link_0", "ee", name);
    ASSERT_TRUE(chain) << chain.error().message;
    EXPECT_EQ(chain->dof(), 7);
  }
}

TEST(RobotModel, UrdfConventionLoadsTheGeneratedFile) {
  const std::string yaml = R"(name: j
arms:
  - name: arm
    base: {rpy: [pi, 0, 0]}
    kinematics:
      convention: urdf
      urdf: {file: urdf/jaco2.urdf, base_link: link_0, tip_link: ee}
    limits: [{continuous: true, vel: 1, acc: 1, jerk: 1}, {continuous: true, vel: 1, acc: 1, jerk: 1},
             {continuous: true, vel: 1, acc: 1, jerk: 1}, {continuous: true, vel: 1, acc: 1, jerk: 1},
             {continuous: true, vel: 1, acc: 1, jerk: 1}, {continuous: true, vel: 1, acc: 1, jerk: 1},
             {continuous: true, vel: 1, acc: 1, jerk: 1}]
    home: [0, 0, 0, 0, 0, 0, 0]
)";
  auto m = load_robot_from_string(yaml, kRobots + "inline.yaml");
  ASSERT_TRUE(m) << m.error().message;
  const RobotModel ref = load("jaco2.yaml");
  ChainState a;
  ChainState b;
  const std::vector<double> q = {0.3, 2.0, -0.5, 1.0, 0.2, 3.0, -1.0};
  m->arms[0].chain.forward(q, a);
  ref.arms[0].chain.forward(q, b);
  EXPECT_LT((a.ee.matrix() - b.ee.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  ASSERT_TRUE(m->arms[0].urdf.has_value());

  std::string bad_tip = yaml;
  bad_tip.replace(bad_tip.find("tip_link: ee"), 12, "tip_link: hand");
  auto e = load_robot_from_string(bad_tip, kRobots + "inline.yaml");
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("inline.yaml: arms[0].kinematics.urdf: "), std::string::npos)
      << e.error().message;
  EXPECT_NE(e.error().message.find("jaco2.urdf: tip_link 'hand' not found"), std::string::npos)
      << e.error().message;
}

// ---- malformed files ------------------------------------------------------------------------

const std::string kGood = R"(name: two_link
arms:
  - name: arm
    base: {xyz: [0, 0, 0.5], rpy: [0, 0, 0]}
    tool: {xyz: [0, 0, 0.1]}
    kinematics:
      convention: dh
      joints:
        - {name: j1, theta_offset: 0, d: 0.3, a: 0.0, alpha: pi/2}
        - {name: j2, theta_offset: -pi/2, d: 0, a: 0.4, alpha: 0}
    limits:
      - {pos_min: -pi, pos_max: pi, vel: 1.0, acc: 2.0, jerk: 10}
      - {continuous: true, vel: 1.0, acc: 2.0, jerk: 10}
    home: [0.1, 0.2]
    capsules:
      - {name: c1, link: 2, p0: [0, 0, 0], p1: [-0.4, 0, 0], radius: 0.05}
static_boxes:
  - {name: table, xyz: [0.5, 0, 0.2], size: [1, 1, 0.04]}
servo: {rate_hz: 500, ft_cutoff_hz: 2.0}
ft_sensor: {arm: 0, link: 2, xyz: [0, 0, 0.02]}
)";

Result<RobotModel> load_mutated(const std::string& from, const std::string& to) {
  std::string text = kGood;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return load_robot_from_string(text, "config/robots/test.yaml");
}

TEST(RobotModelErrors, GoodBaseFileLoads) {
  auto m = load_robot_from_string(kGood, "config/robots/test.yaml");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->arms[0].chain.dof(), 2);
  EXPECT_DOUBLE_EQ(m->servo.rate_hz, 500.0);
  EXPECT_DOUBLE_EQ(m->servo.staleness_ms, 100.0);  // default
  EXPECT_EQ(m->static_boxes[0].size, Eigen::Vector3d(1, 1, 0.04));
  EXPECT_EQ(m->source, "config/robots/test.yaml");
}

struct BadCase {
  const char* from;
  const char* to;
  const char* expect;  // substring of the message
};

TEST(RobotModelErrors, MessagesNameFileAndField) {
  const BadCase cases[] = {
      {"d: 0.3, ", "", "test.yaml: arms[0].kinematics.joints[0]: missing required field 'd'"},
      {"d: 0.3", "d: abc",
       "test.yaml: arms[0].kinematics.joints[0].d: expected a finite number (or a multiple of pi "
       "such as '-pi/2'), got 'abc' (line 9)"},
      {"a: 0.4", "a: .nan", "arms[0].kinematics.joints[1].a: expected a finite number"},
      {"a: 0.4", "a: nan", "arms[0].kinematics.joints[1].a: expected a finite number"},
      {"a: 0.4", "a: .inf", "arms[0].kinematics.joints[1].a: expected a finite number"},
      {"alpha: 0}", "alpha: [0]}", "joints[1].alpha: expected a finite number"},
      {"convention: dh", "convention: spherical",
       "arms[0].kinematics.convention: unknown convention 'spherical' (expected dh, modified_dh "
       "or urdf)"},
      {"radius: 0.05", "radius: -0.05",
       "arms[0].capsules[0].radius: radius must be > 0, got -0.05"},
      {"radius: 0.05", "radius: {r: 1}", "arms[0].capsules[0].radius: expected a finite number"},
      {"link: 2, p0", "link: 3, p0", "arms[0].capsules[0].link: link 3 out of range 0..2"},
      {"link: 2, p0", "link: two, p0", "arms[0].capsules[0].link: expected an integer, got 'two'"},
      {"p1: [-0.4, 0, 0]", "p1: [-0.4, 0]", "capsules[0].p1: expected a list of 3 numbers"},
      {"vel: 1.0, acc: 2.0, jerk: 10}\n      - {cont", "vel: 0, acc: 2.0, jerk: 10}\n      - {cont",
       "arms[0].limits[0].vel: must be > 0, got 0"},
      {"jerk: 10}\n    home", "jerk: -1}\n    home", "arms[0].limits[1].jerk: must be > 0"},
      {"pos_min: -pi, pos_max: pi", "pos_min: 1, pos_max: 1",
       "arms[0].limits[0]: pos_min (1) must be less than pos_max (1)"},
      {"pos_min: -pi, ", "", "arms[0].limits[0]: missing required field 'pos_min'"},
      {"home: [0.1, 0.2]", "home: [4, 0.2]", "arms[0].home: joint 1 home 4 is outside"},
      {"home: [0.1, 0.2]", "home: [0.1]", "arms[0].home: expected 2 joint values, got 1"},
      {"      - {continuous: true, vel: 1.0, acc: 2.0, jerk: 10}\n", "",
       "arms[0].limits: expected a list of 2 joint limits (one per joint), got 1"},
      {"{continuous: true,", "{continuous: maybe,",
       "arms[0].limits[1].continuous: expected true or false"},
      {"{continuous: true,", "{continuous: true, pos_max: 1,",
       "a continuous joint has no position limits"},
      {"name: two_link\n", "", "test.yaml: missing required field 'name'"},
      {"  - name: arm\n", "  - nam: arm\n", "arms[0].nam: unknown field 'nam'"},
      {"size: [1, 1, 0.04]", "size: [1, 0, 0.04]",
       "static_boxes[0].size: all edge lengths must be > 0"},
      {"rate_hz: 500", "rate_hz: -5", "servo: rate_hz must be > 0, got -5"},
      {"ft_cutoff_hz: 2.0", "ft_cutoff_hz: 60", "must be below the Nyquist frequency 50 Hz"},
      {"ft_sensor: {arm: 0", "ft_sensor: {arm: left", "ft_sensor.arm: no arm named 'left'"},
      {"link: 2, xyz: [0, 0, 0.02]", "link: 9, xyz: [0, 0, 0.02]",
       "ft_sensor.link: link 9 out of range"},
  };
  for (const BadCase& c : cases) {
    auto m = load_mutated(c.from, c.to);
    ASSERT_FALSE(m) << "accepted: " << c.to;
    EXPECT_NE(m.error().message.find(c.expect), std::string::npos)
        << "message: " << m.error().message << "\nexpected: " << c.expect;
    EXPECT_EQ(m.error().message.rfind("config/robots/test.yaml: ", 0), 0u) << m.error().message;
  }
}

TEST(RobotModelErrors, JointTypeAndDofLimits) {
  auto t = load_mutated("alpha: pi/2}", "alpha: pi/2, type: spherical}");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("joints[0].type: unknown joint type 'spherical'"),
            std::string::npos)
      << t.error().message;
  auto p = load_mutated("alpha: pi/2}", "alpha: pi/2, type: prismatic}");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->arms[0].chain.joint(0).type, kinematics::JointType::kPrismatic);
  auto empty = load_mutated(
      "        - {name: j1, theta_offset: 0, d: 0.3, a: 0.0, alpha: pi/2}\n"
      "        - {name: j2, theta_offset: -pi/2, d: 0, a: 0.4, alpha: 0}\n",
      "        []\n");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("arms[0].kinematics.joints: expected a list of 1..8 joints"),
            std::string::npos)
      << empty.error().message;
}

TEST(RobotModelErrors, MissingFilesAndIncludes) {
  auto missing = load_robot(kRobots + "does_not_exist.yaml");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("does_not_exist.yaml: cannot open file"),
            std::string::npos);

  const std::string inc = "name: m\narms:\n  - {model: nope.yaml, name: left}\n";
  auto bad_inc = load_robot_from_string(inc, kRobots + "inc.yaml");
  ASSERT_FALSE(bad_inc);
  EXPECT_NE(bad_inc.error().message.find("inc.yaml: arms[0].model: in model 'nope.yaml': "),
            std::string::npos)
      << bad_inc.error().message;
  EXPECT_NE(bad_inc.error().message.find("nope.yaml: cannot open file"), std::string::npos);

  const std::string noname = "name: m\narms:\n  - {model: jaco2.yaml}\n";
  auto nn = load_robot_from_string(noname, kRobots + "inc.yaml");
  ASSERT_FALSE(nn);
  EXPECT_NE(nn.error().message.find("arms[0]: missing required field 'name'"), std::string::npos);

  const std::string dup =
      "name: m\narms:\n  - {model: jaco2.yaml, name: a}\n  - {model: jaco2.yaml, name: a}\n";
  auto d = load_robot_from_string(dup, kRobots + "inc.yaml");
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().message.find("arms[1]: duplicate arm name 'a'"), std::string::npos);

  const std::string urdf_missing = R"(name: u
arms:
  - name: arm
    kinematics: {convention: urdf, urdf: {file: missing.urdf, base_link: a, tip_link: b}}
    limits: [{continuous: true, vel: 1, acc: 1, jerk: 1}]
    home: [0]
)";
  auto um = load_robot_from_string(urdf_missing, kRobots + "u.yaml");
  ASSERT_FALSE(um);
  EXPECT_NE(um.error().message.find("u.yaml: arms[0].kinematics.urdf: "), std::string::npos)
      << um.error().message;
  EXPECT_NE(um.error().message.find("missing.urdf: cannot open URDF file"), std::string::npos);
}

}  // namespace
}  // namespace sai::robot
