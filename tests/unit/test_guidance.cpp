// Global guidance (issue 20 §4, rt/nmpc/guidance.hpp): the planner thread's step never waits for
// the global planner (the worker is held inside a request while plan() keeps returning); the
// hand-over (request, poll, applying a path in the step) allocates nothing on the planner thread;
// the progress monitor asks for a path only after a stall window; a request's path is the same
// every time (seeded sampler and planner, check budget, deterministic shortcut) and keeps the
// clearance.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "rt/nmpc/guidance.hpp"
#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "tests/support/alloc_counter.hpp"
#include "tests/support/nmpc_access.hpp"
#include "tests/support/robot_config.hpp"

namespace sai::rt::nmpc {
namespace {

GoalPose goal_at(const robot::ArmModel& arm, const Eigen::Vector3d& offset) {
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  const Eigen::Vector3d p = fk.ee.translation() + offset;
  const Eigen::Quaterniond q(fk.ee.linear());
  GoalPose g;
  g.position = {p.x(), p.y(), p.z()};
  g.orientation = {q.w(), q.x(), q.y(), q.z()};
  g.stamp_ns = 1;
  return g;
}

NmpcParams small_params() {
  NmpcParams p;
  p.ph = 8;
  p.ch = 4;
  p.max_iterations = 10;
  p.time_budget_ms = 0;
  p.stall_window_s = 0.2;
  return p;
}

TEST(Guidance, PlanStepDoesNotWaitForTheGlobalPlanner) {
  auto robot = test::config_robot("jaco2.yaml");
  std::atomic<bool> release{false};
  std::atomic<int> entered{0};
  GuidanceOptions go;
  go.on_plan_start = [&](std::uint64_t) {
    entered.fetch_add(1);
    while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  GlobalGuidance guidance(robot, 0, go);
  NmpcPlanner planner(robot, 0, small_params());
  planner.set_guidance(&guidance);
  const auto& arm = robot.arms[0];
  ServoSnapshot st;
  for (std::size_t j = 0; j < 7; ++j) st.position[j] = arm.home[j];
  // A goal 20 cm away that the arm is kept from approaching: the state never moves, so the
  // progress monitor sees a stall after its window and asks for a path.
  const GoalPose goal = goal_at(arm, {0.0, -0.2, 0.0});
  const ObstacleSet obstacles{};
  PlannerInput in;
  in.state = &st;
  in.goal = &goal;
  in.obstacles = &obstacles;
  Plan out;
  int requested_at = -1;
  std::int64_t now = 1'000'000'000;
  for (int step = 0; step < 60 && requested_at < 0; ++step) {
    in.now_ns = now;
    (void)planner.plan(in, out);
    if (planner.last_stats().guidance_requested) requested_at = step;
    now += 10'000'000;
  }
  ASSERT_GE(requested_at, 19) << "asked before the 0.2 s window had passed";
  while (entered.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  // The worker is held inside the request: every step still returns, with a plan.
  int returned = 0;
  for (int step = 0; step < 30; ++step) {
    in.now_ns = now;
    const PlanStatus s = planner.plan(in, out);
    EXPECT_NE(s, PlanStatus::kFailed);
    EXPECT_FALSE(planner.last_stats().guided);
    ++returned;
    now += 10'000'000;
  }
  EXPECT_EQ(returned, 30);
  EXPECT_TRUE(guidance.busy());
  release.store(true);
  guidance.wait_idle();
  in.now_ns = now;
  (void)planner.plan(in, out);
  EXPECT_TRUE(planner.last_stats().guidance_applied);
}

TEST(Guidance, HandOverAllocatesNothingOnThePlannerThread) {
  auto robot = test::config_robot("jaco2.yaml");
  GlobalGuidance guidance(robot, 0, GuidanceOptions{});
  NmpcPlanner planner(robot, 0, small_params());
  planner.set_guidance(&guidance);
  NmpcPlannerTestAccess t(planner);
  const auto& arm = robot.arms[0];
  ServoSnapshot st;
  for (std::size_t j = 0; j < 7; ++j) st.position[j] = arm.home[j];
  const GoalPose goal = goal_at(arm, {0.0, -0.2, 0.0});
  const ObstacleSet obstacles{};
  PlannerInput in;
  in.state = &st;
  in.goal = &goal;
  in.obstacles = &obstacles;
  const std::span<const double> q0(st.position.data(), 7);
  std::int64_t now = 1'000'000'000;
  in.now_ns = now;
  (void)t.guide(goal, in, q0);  // starts the progress window
  std::uint64_t allocs = 0;
  {
    test::AllocationGuard guard;
    now += 1'000'000'000;  // past the window, no progress: a request
    in.now_ns = now;
    (void)t.guide(goal, in, q0);
    allocs += guard.count();
  }
  EXPECT_TRUE(t.stats().guidance_requested);
  guidance.wait_idle();
  {
    test::AllocationGuard guard;
    in.now_ns = now + 10'000'000;
    const GoalPose& target = t.guide(goal, in, q0);  // applies the path: the first waypoint
    (void)target;
    allocs += guard.count();
  }
  EXPECT_TRUE(t.stats().guidance_applied);
  EXPECT_EQ(allocs, 0u);
}

TEST(Guidance, SameRequestSamePathAroundAnObstacle) {
  auto robot = test::config_robot("jaco2.yaml");
  const auto& arm = robot.arms[0];
  const GoalPose goal = goal_at(arm, {0.0, -0.35, 0.0});
  // A box across the straight way to the goal.
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  const Eigen::Vector3d mid = fk.ee.translation() + Eigen::Vector3d(0.0, -0.17, 0.0);
  ObstacleSet obstacles;
  obstacles.count = 1;
  obstacles.items[0].shape = ObstacleShape::kBox;
  obstacles.items[0].position = {mid.x(), mid.y(), mid.z()};
  obstacles.items[0].size = {0.1, 0.04, 0.1};
  std::vector<hal::JointArray> q(1);
  for (std::size_t j = 0; j < 7; ++j) q[0][j] = arm.home[j];
  GuidanceOptions go;
  go.timeout_s = 60.0;  // the check budget decides, not the clock
  GuidancePath first;
  for (int round = 0; round < 2; ++round) {
    GlobalGuidance guidance(robot, 0, go);
    (void)guidance.request(q, goal, obstacles, 0.0);
    guidance.wait_idle();
    const GuidancePath& p = guidance.poll();
    ASSERT_TRUE(p.ok) << p.reason;
    ASSERT_GT(p.count, 0);
    if (round == 0) {
      first = p;
      continue;
    }
    EXPECT_EQ(p.count, first.count);
    EXPECT_EQ(p.checks, first.checks);
    for (int k = 0; k < std::min(p.count, first.count); ++k) {
      EXPECT_EQ(p.q[static_cast<std::size_t>(k)], first.q[static_cast<std::size_t>(k)]) << k;
    }
  }
  // Every waypoint keeps the clearance the planner needs (TH + inner margin by default).
  ClearanceMonitor monitor(robot);
  for (int k = 0; k < first.count; ++k) {
    std::vector<hal::JointArray> w{first.q[static_cast<std::size_t>(k)]};
    EXPECT_GE(monitor.min_distance(w, obstacles, 0.0), go.clearance - 1e-6) << k;
  }
}

// Why panda-limits misses its first goal ([0.70, 0, 0.30], success judged at t = 6 s when the
// second goal is issued; issue 20, s26): the scene's sphere (r 0.06, from y = 0.6 at -0.1 m/s)
// is at (0.45, 0, 0.45) then, on the arm. Of many inverse-kinematics solutions of that goal pose
// (random starts over the joint box) none keeps TH from the sphere at t = 6 s, while at t = 4.5 s
// (when the arm is within 7 mm of the goal) some do: the goal is unreachable with the promised
// clearance at the instant the benchmark judges it, and NMPC-MP's 6.6 cm miss is its hard
// clearance constraint yielding to the sphere, not a cost term or a joint limit.
TEST(Guidance, PandaLimitsFirstGoalIsInsideTheSphereWhenItIsJudged) {
  const auto robot = test::config_robot("panda.yaml");
  ASSERT_FALSE(robot.arms.empty());
  const auto scene = load_scene(SAI_CONFIG_DIR "/scenes/panda-limits.yaml", robot);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  const auto params = params_for(robot, &scene->source);
  ASSERT_TRUE(params.has_value());
  const auto& arm = robot.arms[0];
  ClearanceMonitor monitor(robot);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solutions = 0;
  double best_at_4_5 = -1e9;
  double best_at_6 = -1e9;
  for (int k = 0; k < 400; ++k) {
    std::vector<double> q(static_cast<std::size_t>(arm.chain.dof()));
    for (std::size_t j = 0; j < q.size(); ++j) {
      q[j] = arm.limits[j].pos_min + (arm.limits[j].pos_max - arm.limits[j].pos_min) * u(rng);
    }
    if (!solve_ik(arm, scene->goals[0].pose, true, q)) continue;
    ++solutions;
    std::vector<hal::JointArray> qa(1);
    std::copy(q.begin(), q.end(), qa[0].begin());
    best_at_4_5 = std::max(best_at_4_5, monitor.min_distance_arm(0, qa, scene->obstacles, 4.5));
    best_at_6 = std::max(best_at_6, monitor.min_distance_arm(0, qa, scene->obstacles, 6.0));
  }
  ASSERT_GT(solutions, 100);
  EXPECT_GT(best_at_4_5, params->th) << "some goal configuration is clear at t = 4.5 s";
  EXPECT_LT(best_at_6, params->th) << "a goal configuration keeps TH at t = 6 s: the miss would "
                                      "then be the planner's, not the scene's";
}

}  // namespace
}  // namespace sai::rt::nmpc
