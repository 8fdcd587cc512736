// PlanCheck's continuous clearance (issue 20 §2, rt/nmpc/plan_check.hpp): a fast plan whose check
// samples all clear a thin plate but whose interpolated motion cuts through it is rejected (the
// sample-only check accepted it) and passes with the plate out of the way; the executed
// trajectory (the servo's limiter and the actuator lag from the servo's state) rejects a "stop
// now" plan while the arm still moves toward a close box, and accepts it at rest or moving away
// (the deviation is the limiter's, with its direction, not a blanket margin); that executed
// trajectory is what ServoLoop + SimArm really do; the lever bound of motion_bound.hpp holds
// for random joint motions; the ClearanceMonitor's self-collision figure is the check's.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/horizon_obstacles.hpp"
#include "rt/nmpc/motion_bound.hpp"
#include "rt/nmpc/plan_check.hpp"
#include "rt/nmpc/self_collision.hpp"
#include "rt/servo/servo_loop.hpp"
#include "sim/arm/sim_arm.hpp"
#include "tests/support/robot_config.hpp"

namespace sai::rt::nmpc {
namespace {

NmpcParams check_params() {
  NmpcParams p;
  p.ph = 2;
  p.ch = 1;
  p.ts = 0.2;
  p.check_substeps = 2;  // samples 0.1 s apart
  return p;
}

struct Rig {
  robot::RobotModel robot = test::config_robot("jaco2.yaml");
  NmpcParams params = check_params();
  std::vector<CapsuleGeom> capsules = make_capsules(robot.arms[0]);
  std::vector<SelfPair> pairs = make_self_pairs(robot.arms[0], capsules);
  HorizonObstacles obstacles{robot, params.ph* params.check_substeps + 1,
                             params.ts / params.check_substeps};
  PlanCheck check{robot.arms[0], robot.servo, params, capsules, pairs, obstacles};
  hal::JointArray q0{};
  Rig() {
    for (std::size_t j = 0; j < 7; ++j) q0[j] = robot.arms[0].home[j];
  }
  Eigen::Vector3d hand_centre(const hal::JointArray& q) const {
    kinematics::ChainState fk;
    robot.arms[0].chain.forward(std::span<const double>(q.data(), 7), fk);
    return capsule_pose(fk, capsules.back()).translation();
  }
  double clearance(const hal::JointArray& q, const ObstacleSet& set) {
    ClearanceMonitor m(robot);
    std::vector<hal::JointArray> qs{q};
    return m.min_distance(qs, set, 0.0);
  }
};

ObstacleSet box_at(const Eigen::Vector3d& c) {
  ObstacleSet set;
  set.count = 1;
  auto& o = set.items[0];
  o.shape = ObstacleShape::kBox;
  o.position = {c.x(), c.y(), c.z()};
  o.size = {0.03, 0.03, 0.03};
  return set;
}

TEST(PlanCheck, FastPlanCuttingAThinObstacleBetweenClearSamplesIsRejected) {
  Rig r;
  // Joint 1 at 12 rad/s: 1.2 rad between check samples (the hand moves ~0.3 m).
  std::vector<double> u(7, 0.0);
  u[0] = 12.0;
  hal::JointArray qm = r.q0;
  qm[0] += 0.5 * 0.1 * u[0];  // halfway between samples 0 and 1
  ObstacleSet set = box_at(r.hand_centre(qm));
  r.obstacles.build(set, 0);
  // Every check sample clears the box by more than TH (what the sample-only check looked at).
  for (int s = 0; s <= 4; ++s) {
    hal::JointArray qs = r.q0;
    qs[0] += 0.1 * s * u[0];
    EXPECT_GT(r.clearance(qs, set), r.params.th + 0.02) << "sample " << s;
  }
  EXPECT_LT(r.clearance(qm, set), 0.0);  // ... but the motion between them goes through it
  double sd = 0;
  EXPECT_FALSE(r.check.check(r.q0, nullptr, u.data(), sd));
  EXPECT_EQ(r.check.failed_sample(), 1);
  EXPECT_GT(r.check.bisections(), 0);
  EXPECT_GT(sd, r.params.th);  // the samples alone were clear
  // The same plan with the box 0.5 m higher passes: the check does not just refuse speed.
  set.items[0].position[2] += 0.5;
  r.obstacles.build(set, 0);
  EXPECT_TRUE(r.check.check(r.q0, nullptr, u.data(), sd));
}

TEST(PlanCheck, ExecutedTrajectoryRejectsStoppingTooLateTowardAnObstacle) {
  Rig r;
  // The hand moves with joint 1 at 0.5 rad/s; the plan "stand still" (u = 0) is clear, but the
  // servo brakes under its acc / jerk limits and the actuator lags: the hand travels on toward a
  // box 12 mm beyond TH ahead of it.
  hal::JointArray q1 = r.q0;
  q1[0] += 0.01;
  const Eigen::Vector3d c0 = r.hand_centre(r.q0);
  const Eigen::Vector3d dir = (r.hand_centre(q1) - c0).normalized();
  const double rad = r.capsules.back().shape->prim.radius;
  ObstacleSet set = box_at(c0 + dir * (rad + 0.015 + r.params.th + 0.012));
  const double sd0 = r.clearance(r.q0, set);
  ASSERT_GT(sd0, r.params.th + 0.005);
  ASSERT_LT(sd0, r.params.th + 0.02);
  r.obstacles.build(set, 0);
  std::vector<double> still(7, 0.0);
  ExecState ex;
  double sd = 0;
  EXPECT_TRUE(r.check.check(r.q0, &ex, still.data(), sd)) << "arm at rest, plan at rest";
  ex.command[0] = ex.velocity[0] = 0.5;
  EXPECT_TRUE(r.check.check(r.q0, nullptr, still.data(), sd)) << "the plan alone is clear";
  EXPECT_FALSE(r.check.check(r.q0, &ex, still.data(), sd)) << "arm moving toward the box";
  EXPECT_EQ(r.check.failed_sample(), -2);
  EXPECT_LT(r.check.last_min_exec_sd(), r.params.th);
  // Moving away: the servo's deviation points away too (no direction-free blanket margin).
  ex.command[0] = ex.velocity[0] = -0.5;
  EXPECT_TRUE(r.check.check(r.q0, &ex, still.data(), sd)) << "arm moving away";
  // Far from the box the same motion toward it is harmless.
  set.items[0].position[2] += 0.5;
  r.obstacles.build(set, 0);
  ex.command[0] = ex.velocity[0] = 0.5;
  EXPECT_TRUE(r.check.check(r.q0, &ex, still.data(), sd));
}

TEST(PlanCheck, ExecutedTrajectoryIsWhatTheServoAndSimArmDo) {
  // The check's model of the execution against the real thing: ServoLoop (its limiter) on
  // SimArm (actuator lag 20 ms) running the same plan from the same state, servo cycle by cycle.
  Rig r;
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(r.robot.arms[0], sim::SimArmParams{}, [&now] { return now; });
  arm.set_position(r.q0);
  const ServoOptions so = ServoOptions::from_config(r.robot.servo);
  ServoLoop loop(r.robot.arms[0], so, arm);
  const auto period = static_cast<std::int64_t>(1e9 / so.rate_hz);
  loop.post_event(EventType::kEnable, now);
  loop.step(now);
  const std::int64_t goal_stamp = now + 1;  // a goal given after the enable
  // First plan: ramp joints 1, 2 and 4 up for 0.3 s; then plan 2 reverses them.
  auto submit = [&](const std::vector<double>& u) {
    Plan p;
    p.steps = 1;
    p.dt = 0.2;
    p.stamp_ns = now;
    p.goal_stamp_ns = goal_stamp;
    for (int j = 0; j < 7; ++j)
      p.velocity[0][static_cast<std::size_t>(j)] = u[static_cast<std::size_t>(j)];
    loop.submit_plan(p);
  };
  std::vector<double> u1(7, 0.0);
  u1[0] = 0.4;
  u1[1] = -0.3;
  u1[3] = 0.5;
  submit(u1);
  for (int k = 0; k < 300; ++k) {
    now += period;
    if (k % 50 == 49) submit(u1);
    loop.step(now);
  }
  ASSERT_EQ(loop.state(), SafetyState::kEnabled);
  const ServoSnapshot st = loop.last_snapshot();
  std::vector<double> u2(7, 0.0);
  u2[0] = -0.4;
  u2[1] = 0.3;
  u2[3] = -0.2;
  ExecState ex;
  ex.command = st.command;
  ex.command_accel = st.command_accel;
  ex.velocity = st.velocity;
  ObstacleSet none;
  r.obstacles.build(none, 0);
  double sd = 0;
  ASSERT_TRUE(r.check.check(st.position, &ex, u2.data(), sd));
  const auto model = r.check.executed();
  ASSERT_GE(model.size(), 100u);
  submit(u2);
  double worst_model = 0.0;
  double worst_plan = 0.0;
  for (std::size_t k = 1; k < model.size(); ++k) {
    now += period;
    loop.step(now);
    const auto& q = loop.last_snapshot().position;
    for (std::size_t j = 0; j < 7; ++j) {
      worst_model = std::max(worst_model, std::abs(q[j] - model[k][j]));
      const double planned = st.position[j] + u2[j] * static_cast<double>(k) / so.rate_hz;
      worst_plan = std::max(worst_plan, std::abs(q[j] - planned));
    }
  }
  std::cout << "executed vs check's model: max " << worst_model << " rad; vs the plan: max "
            << worst_plan << " rad over " << model.size() - 1 << " servo cycles\n";
  EXPECT_GT(worst_plan, 0.01);                // the servo does deviate from the plan ...
  EXPECT_LT(worst_model, 0.05 * worst_plan);  // ... and the model has that deviation
}

TEST(PlanCheck, LeverBoundCoversTheMeasuredMotionOfEveryBody) {
  for (const char* f : {"jaco2.yaml", "panda.yaml"}) {
    for (const auto model : {robot::CollisionModel::kCapsules, robot::CollisionModel::kSpheres}) {
      auto m = test::config_robot(f);
      auto& arm = m.arms[0];
      if (!arm.use_collision_model(model).has_value()) continue;  // no sphere set for it
      const auto caps = make_capsules(arm);
      const CapsuleLevers lv(arm, caps);
      const int n = arm.chain.dof();
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      kinematics::ChainState fa;
      kinematics::ChainState fb;
      for (int trial = 0; trial < 100; ++trial) {
        std::vector<double> qa(static_cast<std::size_t>(n));
        std::vector<double> qb(static_cast<std::size_t>(n));
        std::array<double, kinematics::kMaxDof> dq{};
        for (int j = 0; j < n; ++j) {
          qa[static_cast<std::size_t>(j)] = 2.5 * u(rng);
          const double d = 0.05 * u(rng);
          qb[static_cast<std::size_t>(j)] = qa[static_cast<std::size_t>(j)] + d;
          dq[static_cast<std::size_t>(j)] = std::abs(d);
        }
        arm.chain.forward(qa, fa);
        arm.chain.forward(qb, fb);
        for (int c = 0; c < lv.capsules(); ++c) {
          const auto& cap = caps[static_cast<std::size_t>(c)];
          const double half = cap.shape->prim.half_length;
          const double rr = cap.shape->prim.radius;
          // End points and points on the surface sphere around each: chord <= path <= bound.
          for (double z : {-half, 0.0, half}) {
            for (const Eigen::Vector3d& off :
                 {Eigen::Vector3d(rr, 0, 0), Eigen::Vector3d(0, -rr, 0), Eigen::Vector3d(0, 0, rr),
                  Eigen::Vector3d(0, 0, 0)}) {
              const Eigen::Vector3d p(off.x(), off.y(), z + off.z());
              const double moved = (capsule_pose(fb, cap) * p - capsule_pose(fa, cap) * p).norm();
              EXPECT_LE(moved, lv.motion(c, dq.data()) + 1e-12) << f << " body " << c;
            }
          }
        }
      }
    }
  }
}

TEST(PlanCheck, MonitorSelfClearanceIsTheChecksSelfDistance) {
  // The ClearanceMonitor (FCL) and the check (our distances) measure the same self pairs.
  auto robot = test::config_robot("panda.yaml");
  const auto& arm = robot.arms[0];
  const auto bodies = make_capsules(arm);
  const auto pairs = make_self_pairs(arm, bodies);
  ASSERT_FALSE(pairs.empty());
  ClearanceMonitor monitor(robot);
  std::mt19937 rng(11);
  kinematics::ChainState fk;
  int close = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<hal::JointArray> q(1);
    for (int j = 0; j < arm.chain.dof(); ++j) {
      const auto& lim = arm.limits[static_cast<std::size_t>(j)];
      std::uniform_real_distribution<double> u(lim.pos_min, lim.pos_max);
      q[0][static_cast<std::size_t>(j)] = u(rng);
    }
    arm.chain.forward(std::span<const double>(q[0].data(), 7), fk);
    const double ours = min_self_distance(fk, bodies, pairs, 1e9) - arm.self_collision.margin_m;
    const double fcl = monitor.min_self_clearance(q);
    EXPECT_NEAR(ours, fcl, 1e-3) << "trial " << trial;  // FCL's GJK tolerance band
    close += ours < 0.05 ? 1 : 0;
  }
  EXPECT_GT(close, 10);  // the comparison covers close and colliding configurations
}

}  // namespace
}  // namespace sai::rt::nmpc
