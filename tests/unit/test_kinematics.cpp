// sai::kinematics::Chain: FK and Jacobians against KDL and central finite differences on the
// Jaco2 (standard DH) and Panda (modified DH) models, DH vs the committed generated URDF, URDF
// parsing errors, and "no heap allocation" in forward() / the Jacobians.
#define EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdlib>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>

#include "shared/kinematics/chain.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/robot/robot_model.hpp"
#include "support/alloc_counter.hpp"

namespace sai::kinematics {
namespace {

constexpr int kConfigs = 1000;
constexpr double kFdStep = 1e-6;
constexpr double kFdTol = 1e-6;

const robot::ArmModel& model(const std::string& name) {
  static std::map<std::string, robot::RobotModel> cache;  // node-stable references
  if (auto it = cache.find(name); it != cache.end()) return it->second.arms.front();
  auto m = robot::load_robot(std::string(SAI_CONFIG_DIR) + "/robots/" + name + ".yaml");
  if (!m) {
    ADD_FAILURE() << m.error().message;
    std::abort();
  }
  return cache.emplace(name, std::move(*m)).first->second.arms.front();
}

std::vector<DhRow> jaco2_rows() {
  const double pi = std::numbers::pi;
  return {{"j1", pi, -0.2755, 0, pi / 2}, {"j2", 0, 0, 0, pi / 2},
          {"j3", 0, -0.41, 0, pi / 2},    {"j4", 0, -0.0098, 0, pi / 2},
          {"j5", 0, -0.3111, 0, pi / 2},  {"j6", pi, 0, 0, -pi / 2},
          {"j7", pi / 2, -0.2638, 0, pi}};
}

std::vector<DhRow> panda_rows() {
  const double pi = std::numbers::pi;
  return {{"j1", 0, 0.333, 0, 0},
          {"j2", 0, 0, 0, -pi / 2},
          {"j3", 0, 0.316, 0, pi / 2},
          {"j4", 0, 0, 0.0825, pi / 2},
          {"j5", 0, 0.384, -0.0825, -pi / 2},
          {"j6", 0, 0, 0, pi / 2},
          {"j7", 0, 0.107, 0.088, pi / 2}};
}

std::vector<double> random_q(std::mt19937& rng, const robot::ArmModel& arm) {
  std::vector<double> q(static_cast<size_t>(arm.chain.dof()));
  for (size_t i = 0; i < q.size(); ++i) {
    const auto& l = arm.limits[i];
    const double lo = l.continuous ? -std::numbers::pi : l.pos_min;
    const double hi = l.continuous ? std::numbers::pi : l.pos_max;
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

KDL::Frame to_kdl(const Eigen::Isometry3d& t) {
  const Eigen::Matrix3d& r = t.linear();
  return KDL::Frame(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0),
                                  r(2, 1), r(2, 2)),
                    KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

Eigen::Isometry3d from_kdl(const KDL::Frame& f) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) t.linear()(r, c) = f.M(r, c);
    t.translation()(r) = f.p(r);
  }
  return t;
}

// Standard DH: Rz(q) * DH(a, alpha, d, theta_offset) per segment (Spong = Table 4.1's order).
KDL::Chain kdl_dh(const std::vector<DhRow>& rows, const Eigen::Isometry3d& tool) {
  KDL::Chain c;
  for (const DhRow& r : rows) {
    c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ),
                              KDL::Frame::DH(r.a, r.alpha, r.d, r.theta_offset)));
  }
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(tool)));
  return c;
}

// Modified DH (Craig): Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i). KDL joints sit at
// the segment root, so row i+1's Craig frame is the tip of segment i and row 1's is a fixed
// leading segment (Rz(q) commutes with the Tz(d) before it).
KDL::Chain kdl_modified_dh(const std::vector<DhRow>& rows, const Eigen::Isometry3d& tool) {
  KDL::Chain c;
  c.addSegment(KDL::Segment(
      KDL::Joint(KDL::Joint::None),
      KDL::Frame::DH_Craig1989(rows[0].a, rows[0].alpha, rows[0].d, rows[0].theta_offset)));
  for (size_t i = 0; i < rows.size(); ++i) {
    const KDL::Frame tip = i + 1 < rows.size()
                               ? KDL::Frame::DH_Craig1989(rows[i + 1].a, rows[i + 1].alpha,
                                                          rows[i + 1].d, rows[i + 1].theta_offset)
                               : KDL::Frame::Identity();
    c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), tip));
  }
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(tool)));
  return c;
}

double pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return std::max((a.translation() - b.translation()).norm(),
                  (a.linear() - b.linear()).cwiseAbs().maxCoeff());
}

// omega such that exp(omega^x) = a * b^T.
Eigen::Vector3d rotation_delta(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::AngleAxisd aa(a * b.transpose());
  return aa.angle() * aa.axis();
}

void compare_with_kdl(const robot::ArmModel& arm, const KDL::Chain& kc) {
  ASSERT_EQ(static_cast<int>(kc.getNrOfJoints()), arm.chain.dof());
  KDL::ChainFkSolverPos_recursive fk(kc);
  KDL::ChainJntToJacSolver jac_solver(kc);
  std::mt19937 rng(1234);
  ChainState s;
  Jacobian6 j;
  double worst_pose = 0.0;
  double worst_jac = 0.0;
  const Eigen::Matrix3d rb = arm.chain.base().linear();
  for (int n = 0; n < kConfigs; ++n) {
    const std::vector<double> q = random_q(rng, arm);
    arm.chain.forward(q, s);
    arm.chain.ee_jacobian(s, j);
    KDL::JntArray kq(static_cast<unsigned>(q.size()));
    for (size_t i = 0; i < q.size(); ++i) kq(static_cast<unsigned>(i)) = q[i];
    KDL::Frame f;
    ASSERT_GE(fk.JntToCart(kq, f), 0);
    worst_pose = std::max(worst_pose, pose_error(arm.chain.base() * from_kdl(f), s.ee));
    KDL::Jacobian kj(static_cast<unsigned>(q.size()));
    ASSERT_GE(jac_solver.JntToJac(kq, kj), 0);
    Eigen::Matrix<double, 6, Eigen::Dynamic> kw(6, q.size());
    kw.topRows<3>() = rb * kj.data.topRows<3>();
    kw.bottomRows<3>() = rb * kj.data.bottomRows<3>();
    worst_jac = std::max(worst_jac, (kw - j).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_pose, 1e-12);
  EXPECT_LT(worst_jac, 1e-12);
}

TEST(KinematicsKdl, Jaco2StandardDhMatchesKdl) {
  const auto& arm = model("jaco2");
  compare_with_kdl(arm, kdl_dh(jaco2_rows(), arm.chain.tool()));
}

TEST(KinematicsKdl, PandaModifiedDhMatchesKdl) {
  const auto& arm = model("panda");
  compare_with_kdl(arm, kdl_modified_dh(panda_rows(), arm.chain.tool()));
}

TEST(KinematicsKdl, StandardDhLinkFramesMatchKdlSegments) {
  const auto& arm = model("jaco2");
  const KDL::Chain kc = kdl_dh(jaco2_rows(), arm.chain.tool());
  KDL::ChainFkSolverPos_recursive fk(kc);
  std::mt19937 rng(99);
  ChainState s;
  for (int n = 0; n < 200; ++n) {
    const std::vector<double> q = random_q(rng, arm);
    arm.chain.forward(q, s);
    KDL::JntArray kq(7);
    for (unsigned i = 0; i < 7; ++i) kq(i) = q[i];
    for (int seg = 1; seg <= 7; ++seg) {
      KDL::Frame f;
      ASSERT_GE(fk.JntToCart(kq, f, seg), 0);
      EXPECT_LT(pose_error(arm.chain.base() * from_kdl(f), s.link[static_cast<size_t>(seg)]),
                1e-12);
    }
  }
}

// Central differences of every Jacobian the chain offers, at kConfigs random configurations.
void check_jacobians_fd(const Chain& chain, const std::vector<std::vector<double>>& configs) {
  const int n = chain.dof();
  ChainState s;
  ChainState sp;
  ChainState sm;
  Jacobian6 j;
  Jacobian3 jp;
  JacobianQuat jq;
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  double worst = 0.0;
  for (const auto& q0 : configs) {
    chain.forward(q0, s);
    // Points rigidly attached to every link (0 = base: zero Jacobian) and the tool frame.
    std::vector<Eigen::Vector3d> local(static_cast<size_t>(n + 1));
    for (auto& p : local) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
    std::vector<Jacobian6> jl(static_cast<size_t>(n + 1));
    std::vector<Jacobian3> jpl(static_cast<size_t>(n + 1));
    for (int l = 0; l <= n; ++l) {
      const Eigen::Vector3d pw = s.link[static_cast<size_t>(l)] * local[static_cast<size_t>(l)];
      chain.point_jacobian(s, l, pw, jl[static_cast<size_t>(l)]);
      chain.position_jacobian(s, l, pw, jpl[static_cast<size_t>(l)]);
      EXPECT_EQ((jl[static_cast<size_t>(l)].topRows<3>() - jpl[static_cast<size_t>(l)])
                    .cwiseAbs()
                    .maxCoeff(),
                0.0);
    }
    chain.ee_jacobian(s, j);
    const Eigen::Quaterniond xi = math::quaternion_from_rotation(s.ee.linear());
    Chain::quaternion_jacobian(xi, j, jq);
    ASSERT_EQ(jq.rows(), 4);
    ASSERT_EQ(jq.cols(), n);
    for (int k = 0; k < n; ++k) {
      std::vector<double> qp = q0;
      std::vector<double> qm = q0;
      qp[static_cast<size_t>(k)] += kFdStep;
      qm[static_cast<size_t>(k)] -= kFdStep;
      chain.forward(qp, sp);
      chain.forward(qm, sm);
      const double h2 = 2.0 * kFdStep;
      // End effector: linear and angular velocity.
      Eigen::Matrix<double, 6, 1> fd;
      fd.head<3>() = (sp.ee.translation() - sm.ee.translation()) / h2;
      fd.tail<3>() = rotation_delta(sp.ee.linear(), sm.ee.linear()) / h2;
      worst = std::max(worst, (fd - j.col(k)).cwiseAbs().maxCoeff());
      // Points on intermediate links.
      for (int l = 0; l <= n; ++l) {
        const auto li = static_cast<size_t>(l);
        Eigen::Matrix<double, 6, 1> fdl;
        fdl.head<3>() = (sp.link[li] * local[li] - sm.link[li] * local[li]) / h2;
        fdl.tail<3>() = rotation_delta(sp.link[li].linear(), sm.link[li].linear()) / h2;
        worst = std::max(worst, (fdl - jl[li].col(k)).cwiseAbs().maxCoeff());
        worst = std::max(worst, (fdl.head<3>() - jpl[li].col(k)).cwiseAbs().maxCoeff());
      }
      // Quaternion rate (eq. 4.41), hemisphere aligned with xi.
      Eigen::Vector4d xp = math::wxyz(math::quaternion_from_rotation(sp.ee.linear()));
      Eigen::Vector4d xm = math::wxyz(math::quaternion_from_rotation(sm.ee.linear()));
      if (xp.dot(math::wxyz(xi)) < 0) xp = -xp;
      if (xm.dot(math::wxyz(xi)) < 0) xm = -xm;
      worst = std::max(worst, ((xp - xm) / h2 - jq.col(k)).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, kFdTol);
}

std::vector<std::vector<double>> random_configs(const robot::ArmModel& arm, int count,
                                                unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::vector<double>> out;
  for (int i = 0; i < count; ++i) out.push_back(random_q(rng, arm));
  return out;
}

TEST(KinematicsFd, Jaco2JacobiansMatchFiniteDifferences) {
  const auto& arm = model("jaco2");
  check_jacobians_fd(arm.chain, random_configs(arm, kConfigs, 5));
}

TEST(KinematicsFd, PandaJacobiansMatchFiniteDifferences) {
  const auto& arm = model("panda");
  check_jacobians_fd(arm.chain, random_configs(arm, kConfigs, 6));
}

constexpr const char* kGenericUrdf = R"(<?xml version="1.0"?>
<robot name="generic">
  <link name="world"/>
  <link name="base"/>
  <link name="a"/>
  <link name="a_fixed"/>
  <link name="b"/>
  <link name="c"/>
  <link name="tip"/>
  <link name="other"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.1 0 0.2" rpy="0 0 0.3"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>
  </joint>
  <joint name="a_to_fixed" type="fixed">
    <parent link="a"/><child link="a_fixed"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.5 0 0"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="a_fixed"/><child link="b"/>
    <origin xyz="0 0.1 0" rpy="0 0.4 0"/>
    <axis xyz="1 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0" rpy="0 0 -0.7"/>
    <axis xyz="0.3 -0.2 0.9"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="c"/><child link="tip"/>
    <origin xyz="0 0 0.15" rpy="0 0.2 0"/>
  </joint>
  <joint name="side" type="fixed">
    <parent link="base"/><child link="other"/>
  </joint>
</robot>
)";

TEST(KinematicsUrdf, GenericChainFoldsFixedJointsAndMatchesManualFk) {
  auto chain = Chain::from_urdf_string(kGenericUrdf, "world", "tip", "generic.urdf");
  ASSERT_TRUE(chain) << chain.error().message;
  ASSERT_EQ(chain->dof(), 3);
  EXPECT_EQ(chain->joint(1).type, JointType::kPrismatic);
  EXPECT_EQ(chain->joint(0).name, "j1");
  auto pose = [](Eigen::Vector3d xyz, Eigen::Vector3d rpy) {
    return math::pose_from_xyz_rpy(xyz, rpy);
  };
  const std::vector<double> q = {0.7, 0.12, -1.3};
  Eigen::Isometry3d ref = pose({0.1, 0, 0.2}, {0, 0, 0.3}) * pose({0, 0, 0.3}, {0.1, 0.2, 0.3});
  ref = ref * Eigen::AngleAxisd(q[0], Eigen::Vector3d::UnitY());
  ref = ref * pose({0.05, 0.02, 0.1}, {0.5, 0, 0}) * pose({0, 0.1, 0}, {0, 0.4, 0});
  ref = ref * Eigen::Translation3d(q[1] * Eigen::Vector3d(1, 1, 0).normalized());
  ref = ref * pose({0.2, 0, 0}, {0, 0, -0.7}) *
        Eigen::AngleAxisd(q[2], Eigen::Vector3d(0.3, -0.2, 0.9).normalized());
  ref = ref * pose({0, 0, 0.15}, {0, 0.2, 0});
  ChainState s;
  chain->forward(q, s);
  EXPECT_LT(pose_error(s.ee, ref), 1e-12);
  std::vector<std::vector<double>> configs;
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 200; ++i) configs.push_back({u(rng), 0.2 * u(rng), u(rng)});
  check_jacobians_fd(*chain, configs);
}

TEST(KinematicsUrdf, PrismaticDhJointMatchesFiniteDifferences) {
  std::vector<DhRow> rows = {{"r", 0.1, 0.2, 0.3, 0.4},
                             {"p", 0.5, 0.1, -0.2, -0.7, JointType::kPrismatic},
                             {"r2", -0.3, 0.05, 0.1, 1.2}};
  for (bool modified : {false, true}) {
    auto chain = modified
                     ? Chain::from_modified_dh(rows, math::pose_from_xyz_rpy({1, 0, 0}, {0, 0, 1}),
                                               Eigen::Isometry3d::Identity())
                     : Chain::from_dh(rows, Eigen::Isometry3d::Identity(),
                                      math::pose_from_xyz_rpy({0, 0, 0.1}, {0.2, 0, 0}));
    ASSERT_TRUE(chain);
    std::vector<std::vector<double>> configs;
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-2, 2);
    for (int i = 0; i < 200; ++i) configs.push_back({u(rng), 0.2 * u(rng), u(rng)});
    check_jacobians_fd(*chain, configs);
  }
}

// The committed URDF (generated from the YAML) loads back into the same kinematics.
void compare_dh_with_committed_urdf(const std::string& name) {
  const auto& arm = model(name);
  ASSERT_TRUE(arm.urdf.has_value());
  auto urdf = Chain::from_urdf_file(*arm.urdf, "link_0", "ee");
  ASSERT_TRUE(urdf) << urdf.error().message;
  ASSERT_EQ(urdf->dof(), arm.chain.dof());
  urdf->set_base(arm.chain.base());
  std::mt19937 rng(31);
  ChainState a;
  ChainState b;
  for (int n = 0; n < kConfigs; ++n) {
    const std::vector<double> q = random_q(rng, arm);
    arm.chain.forward(q, a);
    urdf->forward(q, b);
    ASSERT_LT(pose_error(a.ee, b.ee), 1e-9);
    for (int i = 0; i < arm.chain.dof(); ++i) {
      const auto k = static_cast<size_t>(i);
      ASSERT_LT((a.axis_world[k] - b.axis_world[k]).norm(), 1e-9) << name << " joint " << i + 1;
      ASSERT_LT((a.origin_world[k] - b.origin_world[k]).norm(), 1e-9) << name << " joint " << i;
      // URDF link i is the joint's moving frame; the DH link frame follows by its post.
      ASSERT_LT(pose_error(b.link[k + 1] * arm.chain.joint(i).post, a.link[k + 1]), 1e-9);
    }
  }
}

TEST(KinematicsUrdf, Jaco2DhMatchesCommittedUrdf) { compare_dh_with_committed_urdf("jaco2"); }
TEST(KinematicsUrdf, PandaModifiedDhMatchesCommittedUrdf) {
  compare_dh_with_committed_urdf("panda");
}

TEST(KinematicsUrdf, ToUrdfRoundTripWithPrefix) {
  const auto& arm = model("panda");
  const std::string xml = arm.chain.to_urdf("p", "right_");
  auto back = Chain::from_urdf_string(xml, "right_link_0", "right_ee", "roundtrip");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->joint(0).name, "right_joint_1");
  back->set_base(arm.chain.base());
  ChainState a;
  ChainState b;
  arm.chain.forward(arm.home, a);
  back->forward(arm.home, b);
  EXPECT_LT(pose_error(a.ee, b.ee), 1e-9);
}

TEST(KinematicsUrdf, ErrorsNameFileAndLink) {
  auto tip = Chain::from_urdf_string(kGenericUrdf, "world", "hand", "my.urdf");
  ASSERT_FALSE(tip);
  EXPECT_EQ(tip.error().code, ErrorCode::kNotFound);
  EXPECT_NE(tip.error().message.find("my.urdf"), std::string::npos) << tip.error().message;
  EXPECT_NE(tip.error().message.find("tip_link 'hand' not found"), std::string::npos);

  auto base = Chain::from_urdf_string(kGenericUrdf, "nope", "tip", "my.urdf");
  ASSERT_FALSE(base);
  EXPECT_NE(base.error().message.find("base_link 'nope' not found"), std::string::npos);

  auto below = Chain::from_urdf_string(kGenericUrdf, "a", "other", "my.urdf");
  ASSERT_FALSE(below);
  EXPECT_NE(below.error().message.find("is not below base_link 'a'"), std::string::npos)
      << below.error().message;

  auto none = Chain::from_urdf_string(kGenericUrdf, "base", "other", "my.urdf");
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("no movable joint"), std::string::npos);

  auto bad =
      Chain::from_urdf_string("<robot name='x'><link name='a'/><joint", "a", "a", "bad.urdf");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kParse);
  EXPECT_NE(bad.error().message.find("bad.urdf: not a valid URDF"), std::string::npos);

  auto missing = Chain::from_urdf_file("/nonexistent/robot.urdf", "a", "b");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("/nonexistent/robot.urdf: cannot open"),
            std::string::npos);

  const std::string floating = R"(<robot name="f"><link name="a"/><link name="b"/>
    <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>)";
  auto fl = Chain::from_urdf_string(floating, "a", "b", "f.urdf");
  ASSERT_FALSE(fl);
  EXPECT_EQ(fl.error().code, ErrorCode::kUnsupported);
  EXPECT_NE(fl.error().message.find("joint 'free'"), std::string::npos);
}

TEST(KinematicsDh, RejectsBadTables) {
  EXPECT_FALSE(Chain::from_dh({}, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()));
  std::vector<DhRow> many(kMaxDof + 1);
  auto too_many =
      Chain::from_dh(many, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity());
  ASSERT_FALSE(too_many);
  EXPECT_NE(too_many.error().message.find("expected 1..8"), std::string::npos);
  std::vector<DhRow> nan = {{"j1", 0, std::nan(""), 0, 0}};
  auto n =
      Chain::from_modified_dh(nan, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity());
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("row 0 ('j1') has a non-finite parameter"), std::string::npos);
  JointSpec js;
  js.axis = Eigen::Vector3d(1, 1, 0);
  auto axis =
      Chain::from_joints({js}, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity());
  ASSERT_FALSE(axis);
  EXPECT_NE(axis.error().message.find("unit vector"), std::string::npos);
}

TEST(KinematicsRt, ForwardAndJacobiansDoNotAllocate) {
  for (const char* name : {"jaco2", "panda"}) {
    const auto& arm = model(name);
    const Chain& chain = arm.chain;
    std::array<double, 7> q{0.1, -0.4, 0.3, -1.9, 0.2, 1.4, -0.6};
    ChainState s;
    Jacobian6 j;
    Jacobian3 jp;
    JacobianQuat jq;
    const Eigen::Quaterniond goal(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
    double sink = 0.0;
    std::uint64_t count = 0;
    {
      sai::test::AllocationGuard guard;
      Eigen::internal::set_is_malloc_allowed(false);
      for (int it = 0; it < 100; ++it) {
        q[0] += 1e-3;
        chain.forward(q, s);
        chain.ee_jacobian(s, j);
        chain.point_jacobian(s, 3, s.link[3].translation(), j);
        chain.position_jacobian(s, 5, s.link[5].translation(), jp);
        const Eigen::Quaterniond xi = math::quaternion_from_rotation(s.ee.linear());
        Chain::quaternion_jacobian(xi, j, jq);
        const Eigen::Vector3d e = math::quaternion_error_matrix(goal) * math::wxyz(xi);
        sink += e.norm() + jq.norm() + jp.norm();
      }
      Eigen::internal::set_is_malloc_allowed(true);
      count = guard.count();
    }
    EXPECT_EQ(count, 0u) << name;
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace sai::kinematics
