// The planned-horizon telemetry (issue 19 §2, docs/protocol.md "Planned horizon"):
//  * NmpcPlanner::horizon is the accepted plan's rollout decimated to <= 20 points, with the EE
//    position by FK, the stage cost e^T Q e and the clearance to the obstacles (checked against
//    an independent capsule-sphere distance); none after a failed step; no allocation in our
//    code;
//  * the PlannerThread queues at most horizon_rate_hz horizons, never allocates doing it, and
//    drops (and counts) them when the comms thread has not drained the queue;
//  * horizon_to_wire writes only finite numbers (the host's decode check) and the arm's dof.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "proto/codec.hpp"
#include "rt/comms/horizon_wire.hpp"
#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/plan/fault_injecting_planner.hpp"
#include "rt/plan/planner_thread.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/robot/robot_model.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_arm.hpp"

namespace sai::rt {
namespace {

robot::RobotModel load(const char* file) {
  auto m = robot::load_robot(std::filesystem::path(SAI_CONFIG_DIR) / "robots" / file);
  EXPECT_TRUE(m.has_value()) << m.error().message;
  return *m;
}

Eigen::Vector3d ee_of(const robot::ArmModel& arm, const hal::JointArray& q) {
  kinematics::ChainState fk;
  arm.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(arm.chain.dof())),
                    fk);
  return fk.ee.translation();
}

// Capsule-sphere signed distance without FCL: segment-point distance minus both radii.
double sphere_clearance(const robot::ArmModel& arm, const hal::JointArray& q,
                        const Eigen::Vector3d& c, double r) {
  kinematics::ChainState fk;
  arm.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(arm.chain.dof())),
                    fk);
  double best = std::numeric_limits<double>::infinity();
  for (const auto& cap : arm.capsules) {
    const auto& T = fk.link[static_cast<std::size_t>(cap.link)];
    const Eigen::Vector3d a = T * cap.p0;
    const Eigen::Vector3d b = T * cap.p1;
    const Eigen::Vector3d d = b - a;
    const double len2 = d.squaredNorm();
    const double s = len2 > 0 ? std::clamp((c - a).dot(d) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * d - c).norm() - cap.radius - r);
  }
  return best;
}

struct NmpcCase {
  robot::RobotModel model = load("jaco2.yaml");
  const robot::ArmModel& arm = model.arms[0];
  nmpc::NmpcParams params;
  ServoSnapshot state;
  GoalPose goal;
  NmpcCase() {
    params.time_budget_ms = 0;  // deterministic: the iteration budget only
    state.dof = arm.chain.dof();
    for (int j = 0; j < state.dof; ++j) {
      state.position[static_cast<std::size_t>(j)] = arm.home[static_cast<std::size_t>(j)];
    }
    kinematics::ChainState fk;
    arm.chain.forward(arm.home, fk);
    const Eigen::Vector3d p = fk.ee.translation() + Eigen::Vector3d(0.1, -0.15, 0.0);
    const Eigen::Quaterniond r(fk.ee.linear());
    goal.position = {p.x(), p.y(), p.z()};
    goal.orientation = {r.w(), r.x(), r.y(), r.z()};
    goal.stamp_ns = 1;
  }
};

ObstacleSet sphere_at(const Eigen::Vector3d& c, double r) {
  ObstacleSet o;
  o.count = 1;
  o.items[0].shape = ObstacleShape::kSphere;
  o.items[0].position = {c.x(), c.y(), c.z()};
  o.items[0].size = {r, 0, 0};
  return o;
}

TEST(PlanHorizon, NmpcHorizonIsTheAcceptedRolloutDecimated) {
  NmpcCase k;
  nmpc::NmpcPlanner planner(k.model, 0, k.params);
  const Eigen::Vector3d centre = ee_of(k.arm, k.state.position) + Eigen::Vector3d(0.0, 0.0, 0.15);
  const double radius = 0.04;
  const ObstacleSet obs = sphere_at(centre, radius);
  PlannerInput in{1'000'000'000, &k.state, &k.goal, &obs};
  Plan plan;
  ASSERT_EQ(planner.plan(in, plan), PlanStatus::kOk);
  PlannedHorizon h;
  ASSERT_TRUE(planner.horizon(h));
  const int ph = k.params.ph;
  ASSERT_EQ(ph, 20);  // Table 4.2
  EXPECT_EQ(h.horizon_steps, ph);
  EXPECT_EQ(h.dof, k.arm.chain.dof());
  EXPECT_EQ(h.count, 11);  // steps 0, 2, ..., 20
  ASSERT_LE(h.count, kMaxHorizonPoints);
  EXPECT_DOUBLE_EQ(h.points[0].t_s, 0.0);
  EXPECT_NEAR(h.points[static_cast<std::size_t>(h.count - 1)].t_s, ph * k.params.ts, 1e-12);
  for (int j = 0; j < h.dof; ++j) {
    EXPECT_DOUBLE_EQ(h.points[0].q[static_cast<std::size_t>(j)],
                     k.state.position[static_cast<std::size_t>(j)]);
  }
  // The rollout is the plan: q advances by the plan's velocities (input k over step k, held).
  hal::JointArray q = k.state.position;
  for (int i = 1; i <= 2; ++i) {
    for (int j = 0; j < h.dof; ++j) {
      q[static_cast<std::size_t>(j)] +=
          k.params.ts * plan.velocity[static_cast<std::size_t>(i - 1)][static_cast<std::size_t>(j)];
    }
  }
  for (int j = 0; j < h.dof; ++j) {
    EXPECT_NEAR(h.points[1].q[static_cast<std::size_t>(j)], q[static_cast<std::size_t>(j)], 1e-12);
  }
  const Eigen::Vector3d g(k.goal.position[0], k.goal.position[1], k.goal.position[2]);
  ASSERT_TRUE(h.has_clearance);
  for (int p = 0; p < h.count; ++p) {
    const auto& pt = h.points[static_cast<std::size_t>(p)];
    const Eigen::Vector3d ee = ee_of(k.arm, pt.q);
    EXPECT_NEAR((ee - Eigen::Vector3d(pt.ee[0], pt.ee[1], pt.ee[2])).norm(), 0.0, 1e-12);
    // Orientation kept at the start's: the stage cost is at least the position part.
    EXPECT_GE(pt.stage_cost, k.params.q_pos * (g - ee).squaredNorm() - 1e-12);
    EXPECT_NEAR(pt.clearance, sphere_clearance(k.arm, pt.q, centre, radius), 1e-4) << p;
    if (p > 0) {
      EXPECT_GE(pt.clearance, h.min_clearance - 1e-4);
    }
  }
  // The plan heads for the goal: the last step costs less than the first.
  EXPECT_LT(h.points[static_cast<std::size_t>(h.count - 1)].stage_cost, h.points[0].stage_cost);
  EXPECT_GT(h.cost, h.points[0].stage_cost);
  EXPECT_GE(h.min_clearance, k.params.th - k.params.check_tol);

  // Without obstacles: no clearance, and our code allocates nothing.
  const ObstacleSet none;
  PlannerInput in2{1'100'000'000, &k.state, &k.goal, &none};
  ASSERT_NE(planner.plan(in2, plan), PlanStatus::kFailed);
  {
    test::AllocationGuard guard;
    ASSERT_TRUE(planner.horizon(h));
    EXPECT_EQ(guard.count(), 0u);
  }
  EXPECT_FALSE(h.has_clearance);
  EXPECT_EQ(h.points[0].clearance, 0.0);

  // A failed step (goal inside an obstacle) has no horizon: nothing stale is shown.
  // (Off-centre: a sphere centred exactly on the goal point makes FCL's GJK query spin.)
  const ObstacleSet at_goal = sphere_at(g + Eigen::Vector3d(0.01, 0.005, 0.0), 0.05);
  PlannerInput in3{1'200'000'000, &k.state, &k.goal, &at_goal};
  ASSERT_EQ(planner.plan(in3, plan), PlanStatus::kFailed);
  EXPECT_FALSE(planner.horizon(h));
}

// A planner with a constant plan and a horizon of three points.
class HorizonPlanner : public Planner {
 public:
  PlanStatus plan(const PlannerInput& in, Plan& out) noexcept override {
    out.steps = 1;
    out.dt = 0.01;
    out.velocity[0].fill(0.0);
    out.stamp_ns = in.now_ns;
    return PlanStatus::kOk;
  }
  bool horizon(PlannedHorizon& out) noexcept override {
    ++calls;
    out.dof = 3;
    out.count = 3;
    out.horizon_steps = 2;
    for (int k = 0; k < 3; ++k) out.points[static_cast<std::size_t>(k)].t_s = 0.1 * k;
    return true;
  }
  const char* name() const noexcept override { return "fake"; }
  int calls = 0;
};

TEST(PlanHorizon, PlannerThreadQueuesAtItsRateDropsWhenFullAndNeverAllocates) {
  auto arm = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  hal::MockArm hal(3, 0, [&] { return now; });
  hal.set_position(arm.home);
  ServoLoop loop(arm, ServoOptions{}, hal);
  HorizonPlanner fake;
  PlannerThreadOptions o;
  o.horizon_rate_hz = 10.0;
  PlannerThread planner(loop, fake, o);
  loop.post_event(EventType::kEnable);
  loop.step(now);
  GoalPose g;
  g.position = {0.3, 0.0, 0.3};
  g.stamp_ns = now;
  planner.submit_goal(g);
  // 1 s of planning at 100 Hz, nobody draining: 10 horizons due, the queue takes 4.
  std::uint64_t allocations = 0;
  for (int i = 0; i < 100; ++i) {
    now += 10'000'000;
    loop.step(now);
    test::AllocationGuard guard;
    (void)planner.step(now);
    allocations += guard.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(fake.calls, 10);  // the rate, not every step
  auto s = planner.stats();
  EXPECT_EQ(s.horizons, 4u);
  EXPECT_EQ(s.horizons_dropped, 6u);
  EXPECT_EQ(s.plans, 100u);  // dropping a horizon never costs a plan
  PlannedHorizon h;
  std::uint64_t last_seq = 0;
  int popped = 0;
  while (planner.pop_horizon(h)) {
    ++popped;
    EXPECT_GT(h.plan_seq, last_seq);
    EXPECT_EQ(h.count, 3);
    EXPECT_EQ(h.goal_seq, g.seq);
    last_seq = h.plan_seq;
  }
  EXPECT_EQ(popped, 4);
  // Drained: the next one due goes through and carries the drop count.
  now += 100'000'000;
  loop.step(now);
  (void)planner.step(now);
  ASSERT_TRUE(planner.pop_horizon(h));
  EXPECT_EQ(h.dropped, 6u);
  EXPECT_EQ(planner.stats().horizons, 5u);
  // Off: rate 0.
  PlannerThreadOptions off;
  off.horizon_rate_hz = 0.0;
  HorizonPlanner fake2;
  PlannerThread quiet(loop, fake2, off);
  quiet.submit_goal(g);
  for (int i = 0; i < 20; ++i) {
    now += 10'000'000;
    loop.step(now);
    (void)quiet.step(now);
  }
  EXPECT_EQ(fake2.calls, 0);
  EXPECT_FALSE(quiet.pop_horizon(h));
}

// sai-rt --inject planner_fail wraps the planner: its horizon is the inner one's, none while a
// step is injected.
TEST(PlanHorizon, FaultInjectionForwardsTheInnerHorizonOutsideItsWindows) {
  auto inner = std::make_unique<HorizonPlanner>();
  HorizonPlanner* raw = inner.get();
  FaultInjectingPlanner f(std::move(inner), {{0, 1'000'000'000}}, [] { return std::int64_t{1}; });
  ServoSnapshot state;
  GoalPose goal;
  ObstacleSet none;
  Plan plan;
  PlannedHorizon h;
  ASSERT_EQ(f.plan({500'000'000, &state, &goal, &none}, plan), PlanStatus::kFailed);
  EXPECT_FALSE(f.horizon(h));
  EXPECT_EQ(raw->calls, 0);
  ASSERT_EQ(f.plan({2'000'000'000, &state, &goal, &none}, plan), PlanStatus::kOk);
  ASSERT_TRUE(f.horizon(h));
  EXPECT_EQ(h.count, 3);
  EXPECT_EQ(raw->calls, 1);
}

TEST(PlanHorizon, WireHasOnlyFiniteNumbersAndTheArmsDof) {
  PlannedHorizon h;
  h.dof = 6;
  h.count = 2;
  h.horizon_steps = 20;
  h.has_clearance = true;
  h.min_clearance = 0.05;
  h.cost = 1.5;
  h.stamp_ns = 123;
  h.plan_seq = 7;
  h.goal_seq = 3;
  for (int k = 0; k < 2; ++k) {
    auto& p = h.points[static_cast<std::size_t>(k)];
    p.t_s = 0.1 * k;
    p.q.fill(0.5 + k);
    p.ee = {0.1, 0.2, 0.3 + k};
    p.stage_cost = 1.0 - k;
    p.clearance = 0.05 + k;
  }
  v1::Frame f;
  horizon_to_wire(h, "right", "nmpc", *f.mutable_plan_horizon());
  const auto& w = f.plan_horizon();
  EXPECT_EQ(w.arm(), "right");
  EXPECT_EQ(w.planner(), "nmpc");
  EXPECT_EQ(w.plan_seq(), 7u);
  EXPECT_EQ(w.horizon_steps(), 20u);
  ASSERT_EQ(w.points_size(), 2);
  EXPECT_EQ(w.points(1).position_size(), 6);
  EXPECT_DOUBLE_EQ(w.points(1).ee().z(), 1.3);
  EXPECT_TRUE(w.has_clearance());
  EXPECT_DOUBLE_EQ(w.points(1).clearance(), 1.05);
  proto::stamp(f, "sai-rt", 1);
  const std::string bytes = proto::encode(f);
  auto back = proto::decode(bytes.data(), bytes.size());
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->plan_horizon().points_size(), 2);
  // A non-finite clearance (no obstacle near) must not reach the wire: no clearance at all.
  h.points[1].clearance = std::numeric_limits<double>::infinity();
  horizon_to_wire(h, "right", "nmpc", *f.mutable_plan_horizon());
  EXPECT_FALSE(f.plan_horizon().has_clearance());
  EXPECT_EQ(f.plan_horizon().points(1).clearance(), 0.0);
  EXPECT_EQ(proto::first_non_finite(f), "");
}

}  // namespace
}  // namespace sai::rt
