// Plans through the servo loop: RMRC reaches a goal on Jaco2 and Panda (virtual time, mock
// HAL), the latest command kind (jog or goal) wins, plans for a cleared goal are void, bad plans
// are rejected, planner failure is the Hold reason once the last plan runs out.
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

#include <gtest/gtest.h>
#include <Eigen/SVD>

#include "hal/mock/mock_arm.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/plan/rmrc_planner.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"
#include "support/test_arm.hpp"
#include "support/wait.hpp"

namespace sai::rt {
namespace {

class FailingPlanner : public Planner {
 public:
  PlanStatus plan(const PlannerInput&, Plan&) noexcept override { return PlanStatus::kFailed; }
  const char* name() const noexcept override { return "failing"; }
  const char* failure_reason() const noexcept override { return "infeasible"; }
};

struct Closed {
  explicit Closed(const robot::ArmModel& a)
      : arm(a), hal(a.chain.dof(), 0, [this] { return now; }), loop(a, ServoOptions{}, hal) {
    hal.set_position(a.home);
  }
  void run(PlannerThread& planner, double seconds) {
    const int cycles = static_cast<int>(seconds * 1000);
    for (int i = 0; i < cycles; ++i) {
      now += 1'000'000;
      if (i % 10 == 0) planner.step(now);
      loop.step(now);
    }
  }
  const robot::ArmModel& arm;
  std::int64_t now = 1'000'000'000;
  hal::MockArm hal;
  ServoLoop loop;
};

GoalPose offset_goal(const robot::ArmModel& arm, const Eigen::Vector3d& dp) {
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  GoalPose g;
  const Eigen::Vector3d p = fk.ee.translation() + dp;
  const Eigen::Quaterniond q(fk.ee.linear());
  g.position = {p.x(), p.y(), p.z()};
  g.orientation = {q.w(), q.x(), q.y(), q.z()};
  g.stamp_ns = 1;  // callers give it after the enable (motion authority)
  return g;
}

void expect_reaches(const char* robot_file) {
  auto model = robot::load_robot(std::filesystem::path(SAI_CONFIG_DIR) / "robots" / robot_file);
  ASSERT_TRUE(model.has_value()) << model.error().message;
  const auto& arm = model->arms[0];
  Closed c(arm);
  RmrcPlanner rmrc(arm);
  PlannerThread planner(c.loop, rmrc, {});
  c.loop.post_event(EventType::kEnable);
  c.loop.step(c.now);
  GoalPose g = offset_goal(arm, {0.08, -0.05, 0.06});
  g.stamp_ns = c.now;
  planner.submit_goal(g);
  c.run(planner, 6.0);
  kinematics::ChainState fk;
  arm.chain.forward(std::span<const double>(c.hal.plant().position.data(),
                                            static_cast<std::size_t>(arm.chain.dof())),
                    fk);
  const Eigen::Vector3d p(g.position[0], g.position[1], g.position[2]);
  EXPECT_LT((fk.ee.translation() - p).norm(), 2e-3) << robot_file;
  EXPECT_EQ(c.loop.state(), SafetyState::kEnabled);  // holding at the goal with zero plans
  EXPECT_EQ(planner.stats().last_status, PlanStatus::kReached);
  EXPECT_GT(c.loop.last_snapshot().plan_seq, 100u);
}

TEST(RmrcPlanner, ReachesGoalThroughServoOnJaco2) { expect_reaches("jaco2.yaml"); }
TEST(RmrcPlanner, ReachesGoalThroughServoOnPanda) { expect_reaches("panda.yaml"); }

// The pour task's motion (docs/pouring.md): the Jaco2 tilts a cup about a pivot 38 mm ahead of
// the hand at the arm's full speed, then turns back. With the joints' acceleration limits applied
// joint by joint (the servo's limiter alone) the reversal bent the path: the pivot lifted and
// slid by ~15 mm and a honey stream left the bowl. One acceleration factor for every joint keeps
// the pivot closer. Returns the largest pivot deviation (m) over the motion.
double pivot_drift_tilting_and_back(const robot::ArmModel& arm, RmrcOptions options) {
  Closed c(arm);
  RmrcPlanner rmrc(arm, options);
  PlannerThread planner(c.loop, rmrc, {});
  c.loop.post_event(EventType::kEnable);
  c.loop.step(c.now);
  kinematics::ChainState fk;
  const auto fk_now = [&] {
    arm.chain.forward(std::span<const double>(c.hal.plant().position.data(),
                                              static_cast<std::size_t>(arm.chain.dof())),
                      fk);
    return fk.ee;
  };
  // Lower the hand to the twin's pour height first (upright), as the approach does.
  GoalPose g = offset_goal(arm, {0.0, 0.0, -0.25});
  g.stamp_ns = c.now;
  planner.submit_goal(g);
  c.run(planner, 4.0);
  const Eigen::Isometry3d ee0 = fk_now();
  Eigen::Vector3d ahead = ee0.translation() - fk.link[0].translation();
  ahead.z() = 0.0;
  ahead.normalize();
  const Eigen::Vector3d pivot = ee0.translation() + 0.038 * ahead;
  const Eigen::Vector3d pivot_in_ee = ee0.inverse() * pivot;
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(ahead);
  const auto tilt_of = [&](const Eigen::Isometry3d& ee) {
    const Eigen::Vector3d z = ee.linear() * (ee0.linear().transpose() * Eigen::Vector3d::UnitZ());
    return std::atan2(z.dot(ahead), z.z());
  };
  double cmd = 0.0, drift = 0.0;
  bool back = false;
  for (int step = 0; step < 200 && !(back && cmd <= 0.0); ++step) {  // 50 ms steps, <= 10 s
    const Eigen::Isometry3d ee = fk_now();
    const double tilt = tilt_of(ee);
    if (!back && cmd >= 1.9) back = true;
    cmd = back ? std::max(0.0, std::min(cmd, tilt) - 0.075)
               : std::min(cmd + 0.075, std::max(0.0, tilt) + 0.35);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(cmd, axis).toRotationMatrix() * ee0.linear();
    const Eigen::Vector3d p = pivot - r * pivot_in_ee;
    const Eigen::Quaterniond q(r);
    g.position = {p.x(), p.y(), p.z()};
    g.orientation = {q.w(), q.x(), q.y(), q.z()};
    g.stamp_ns = c.now;
    planner.submit_goal(g);
    for (int i = 0; i < 50; ++i) {
      c.now += 1'000'000;
      if (i % 10 == 0) planner.step(c.now);
      c.loop.step(c.now);
      if (i % 10 == 0) drift = std::max(drift, (fk_now() * pivot_in_ee - pivot).norm());
    }
  }
  EXPECT_TRUE(back);
  EXPECT_EQ(c.loop.state(), SafetyState::kEnabled);
  return drift;
}

TEST(RmrcPlanner, KeepsThePivotWhileTheTiltTurnsBack) {
  auto model = robot::load_robot(std::filesystem::path(SAI_CONFIG_DIR) / "robots" / "jaco2.yaml");
  ASSERT_TRUE(model.has_value()) << model.error().message;
  RmrcOptions joint_by_joint;
  joint_by_joint.accel_fraction = 0.0;
  const double before = pivot_drift_tilting_and_back(model->arms[0], joint_by_joint);
  const double after = pivot_drift_tilting_and_back(model->arms[0], RmrcOptions{});
  std::printf("pivot drift: joint by joint %.1f mm, one factor %.1f mm\n", before * 1e3,
              after * 1e3);
  EXPECT_GT(before, 0.025);  // the defect, reproduced (37 mm)
  EXPECT_LT(after, 0.015);   // 10.3 mm: RMRC lags the goal, 0.35 rad ahead, where it starts
}

// The honey 150 g PD pour of the stack (docs/pouring.md "Reach"), on the Jaco2 after the twin's
// approach (the hand from home to 0.17 m above the bowl): the tilt goal runs 0.35 rad ahead of
// the measured tilt, the pivot moves forward past 1.27 rad as the pour task's lip_over_receiver
// does, and when the measured tilt reaches `reverse_at` the goal drops just below it and holds
// (the PD reversing). Returns the worst distance (m) of the cup's pivot from where the goal puts
// it at the measured tilt, in the tilt plane, and the smallest singular value of the Jacobian.
struct PourMotion {
  double pivot_err = 0.0;
  double min_sv = 1e9;
};
PourMotion pour_and_reverse(const robot::ArmModel& arm, double reverse_at) {
  Closed c(arm);
  RmrcPlanner rmrc(arm);
  PlannerThread planner(c.loop, rmrc, {});
  c.loop.post_event(EventType::kEnable);
  c.loop.step(c.now);
  kinematics::ChainState fk;
  kinematics::Jacobian6 jac(6, arm.chain.dof());
  const auto fk_now = [&] {
    arm.chain.forward(std::span<const double>(c.hal.plant().position.data(),
                                              static_cast<std::size_t>(arm.chain.dof())),
                      fk);
    return fk.ee;
  };
  GoalPose g = offset_goal(arm, {0.0557, 0.0012, -0.4176});  // the stack's pour start pose
  g.stamp_ns = c.now;
  planner.submit_goal(g);
  c.run(planner, 8.0);
  const Eigen::Isometry3d ee0 = fk_now();
  Eigen::Vector3d ahead = ee0.translation() - fk.link[0].translation();
  ahead.z() = 0.0;
  ahead.normalize();
  const Eigen::Vector3d pivot0 = ee0.translation() + 0.038 * ahead;  // the cup's outer radius
  const Eigen::Vector3d pivot_in_ee = ee0.inverse() * pivot0;
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(ahead);
  // The pivot along `ahead` from the pour position: lip_over_receiver for the 70 x 90 mm cup,
  // the pivot 44 mm before the bowl's centre, grasped 55 mm above its bottom.
  const auto pivot_at = [&](double t) {
    double x = 0.0;
    if (t > M_PI / 4) x = std::max(0.0, 0.044 - 0.035 * (std::cos(t) + std::sin(t)));
    return pivot0 + x * ahead;
  };
  const auto tilt_of = [&](const Eigen::Isometry3d& ee) {
    const Eigen::Vector3d z = ee.linear() * (ee0.linear().transpose() * Eigen::Vector3d::UnitZ());
    return std::atan2(z.dot(ahead), z.z());
  };
  PourMotion m;
  double cmd = 0.0;
  int reversed = -1;
  for (int step = 0; step < 400 && (reversed < 0 || step - reversed < 40); ++step) {
    const double tilt = tilt_of(fk_now());
    if (reversed < 0 && tilt >= reverse_at) {
      reversed = step;
      cmd = tilt - 0.01;
    } else if (reversed < 0) {
      cmd = std::min(cmd + 0.075, std::max(0.0, tilt) + 0.35);
    }
    const Eigen::Matrix3d r = Eigen::AngleAxisd(cmd, axis).toRotationMatrix() * ee0.linear();
    const Eigen::Vector3d p = pivot_at(cmd) - r * pivot_in_ee;
    const Eigen::Quaterniond q(r);
    g.position = {p.x(), p.y(), p.z()};
    g.orientation = {q.w(), q.x(), q.y(), q.z()};
    g.stamp_ns = c.now;
    planner.submit_goal(g);
    for (int i = 0; i < 50; ++i) {
      c.now += 1'000'000;
      if (i % 10 == 0) planner.step(c.now);
      c.loop.step(c.now);
      if (i % 10 != 0) continue;
      const Eigen::Isometry3d ee = fk_now();
      Eigen::Vector3d e = ee * pivot_in_ee - pivot_at(tilt_of(ee));
      e -= e.dot(axis) * axis;
      m.pivot_err = std::max(m.pivot_err, e.norm());
      arm.chain.ee_jacobian(fk, jac);
      m.min_sv = std::min(
          m.min_sv,
          Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(jac)).singularValues().minCoeff());
    }
  }
  EXPECT_GE(reversed, 0) << "the tilt never reached " << reverse_at;
  EXPECT_EQ(c.loop.state(), SafetyState::kEnabled);
  return m;
}

TEST(RmrcPlanner, LosesThePivotPastTheJaco2sElbowSingularity) {
  // Why honey 150 g spilled (docs/pouring.md "Reach"): near 1.78 rad holding the pivot needs the
  // Jaco2's joint 4 straight (pi), where the Jacobian is singular. Reversing there, RMRC held the
  // orientation and lost the pivot by ~35 mm (the stack's trace: 25-30 mm, the lip 40 mm behind
  // the bowl's centre); reversing at the pour task's reach limit (host/pour/reach.hpp: the last
  // tilt with the smallest singular value >= 0.03, 1.72 rad here) it holds it within ~1 cm.
  auto model = robot::load_robot(std::filesystem::path(SAI_CONFIG_DIR) / "robots" / "jaco2.yaml");
  ASSERT_TRUE(model.has_value()) << model.error().message;
  const PourMotion inside = pour_and_reverse(model->arms[0], 1.70);
  const PourMotion past = pour_and_reverse(model->arms[0], 1.80);
  std::printf(
      "reversing at 1.70 rad: pivot error %.1f mm, singular value >= %.3f; at 1.80 rad: "
      "%.1f mm, >= %.4f\n",
      inside.pivot_err * 1e3, inside.min_sv, past.pivot_err * 1e3, past.min_sv);
  EXPECT_LT(past.min_sv, 0.01);  // through the singularity
  EXPECT_GT(past.pivot_err, 0.025);
  EXPECT_GT(inside.min_sv, 0.02);
  EXPECT_LT(inside.pivot_err, 0.012);
}

TEST(ServoPlanInput, LatestCommandKindWinsAndBadPlansAreRejected) {
  auto arm = test::make_test_arm(3, true, 1.0, 50.0, 5000.0);  // agile: ramps take a few ms
  std::int64_t now = 1'000'000'000;
  hal::MockArm hal(3, 10000, [&] { return now; });
  ServoLoop loop(arm, ServoOptions{}, hal);
  loop.post_event(EventType::kEnable);
  loop.step(now += 1'000'000);
  for (int i = 0; i < 50; ++i) loop.step(now += 1'000'000);  // Ready, no input yet
  Plan p;
  p.steps = 2;
  p.dt = 0.05;
  p.velocity[0] = {0.1, 0.1, 0.1};
  p.velocity[1] = {0.2, 0.2, 0.2};
  p.stamp_ns = now - 45'000'000;  // 5 ms into the plan's second step
  p.goal_stamp_ns = now;          // a goal given after the enable
  loop.submit_plan(p);
  for (int i = 0; i < 50; ++i) loop.step(now += 1'000'000);  // age 95 ms: still fresh
  // In the plan's second step its second velocity applies (ramped by the limiter).
  EXPECT_NEAR(loop.last_snapshot().command[0], 0.2, 1e-9);
  Setpoint sp;
  sp.velocity = {-0.1, -0.1, -0.1};
  sp.stamp_ns = now;
  loop.submit_setpoint(sp);  // a jog newer than the goal: the jog wins and cancels the goal
  for (int i = 0; i < 50; ++i) loop.step(now += 1'000'000);
  EXPECT_NEAR(loop.last_snapshot().command[0], -0.1, 1e-9);
  EXPECT_GT(loop.last_snapshot().goal_floor_ns, p.goal_stamp_ns);
  // A fresh plan for the cancelled goal is void; one for a goal newer than the jog wins.
  Plan old_goal = p;
  old_goal.stamp_ns = now;
  loop.submit_plan(old_goal);
  loop.step(now += 1'000'000);
  EXPECT_EQ(loop.counters().plans_void, 1u);
  Plan new_goal = p;
  new_goal.stamp_ns = now;
  new_goal.goal_stamp_ns = now;
  sp.stamp_ns = now - 2'000'000;  // the jog stream is still fresh, but older than the goal
  loop.submit_setpoint(sp);
  loop.step(now += 1'000'000);
  loop.submit_plan(new_goal);
  for (int i = 0; i < 40; ++i) loop.step(now += 1'000'000);
  EXPECT_NEAR(loop.last_snapshot().command[0], 0.1, 1e-9);  // the new goal's first step
  Plan bad = new_goal;
  bad.stamp_ns = now;
  bad.velocity[1][2] = std::numeric_limits<double>::infinity();
  loop.submit_plan(bad);
  loop.step(now += 1'000'000);
  EXPECT_EQ(loop.counters().plans_rejected, 1u);
  Plan zero_dt = new_goal;
  zero_dt.dt = 0.0;
  loop.submit_plan(zero_dt);
  loop.step(now += 1'000'000);
  EXPECT_EQ(loop.counters().plans_rejected, 2u);
  for (const auto& c : hal.commands()) {
    for (double v : c.velocity) ASSERT_TRUE(std::isfinite(v));
  }
}

TEST(PlannerThread, FailureBecomesTheHoldReason) {
  auto arm = test::make_test_arm(3, true);
  Closed c(arm);
  RmrcPlanner rmrc(arm);
  PlannerThread good(c.loop, rmrc, {});
  c.loop.post_event(EventType::kEnable);
  c.loop.step(c.now);
  GoalPose g = offset_goal(arm, {0.05, 0.0, 0.0});
  g.stamp_ns = c.now;
  good.submit_goal(g);
  c.run(good, 0.2);
  ASSERT_EQ(c.loop.state(), SafetyState::kEnabled);
  FailingPlanner failing;
  PlannerThread bad(c.loop, failing, {});
  bad.submit_goal(g);  // the same goal, now failing to plan
  c.run(bad, 0.5);
  EXPECT_EQ(c.loop.state(), SafetyState::kHold);
  EXPECT_EQ(c.loop.reason(), Reason::kPlannerFailure);
  EXPECT_GT(bad.stats().failures, 10u);
  // Why it holds (issue 20 §5): the planner's reason of its last failed step.
  EXPECT_STREQ(bad.stats().last_failure, "infeasible");
  EXPECT_STREQ(good.stats().last_failure, "");
}

TEST(PlannerThread, RunsAsAThreadAndCountsSteps) {
  auto arm = test::make_test_arm(3, true);
  hal::MockArm hal(3, 0);
  ServoLoop loop(arm, ServoOptions{}, hal);
  RmrcPlanner rmrc(arm);
  PlannerThreadOptions o;
  o.thread.priority = 0;
  PlannerThread planner(loop, rmrc, o);
  ASSERT_TRUE(planner.start().has_value());
  // Servo cycles until the planner thread has stepped a few times (bounded wait, no fixed count).
  EXPECT_TRUE(test::wait_until([&] {
    loop.step(realtime::monotonic_ns());
    return planner.stats().steps > 3u;
  }));
  planner.request_stop();
  planner.join();
  EXPECT_GT(planner.stats().steps, 3u);
  EXPECT_GT(planner.plan_time().count(), 3u);
}

}  // namespace
}  // namespace sai::rt
