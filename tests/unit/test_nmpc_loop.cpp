// NMPC-MP in the closed loop (planner + ServoLoop + SimArm, virtual clock), issue 3 §5:
// seeded random scenes never violate TH in what was executed; warm start needs fewer SQP
// evaluations than cold; restoration makes an infeasible guess feasible; a crossing dynamic
// obstacle keeps clearance >= 0; Panda stays inside its joint limits; a goal inside an obstacle
// ends in Hold(planner-failure) without collision. Short horizons and runs keep this fast;
// nothing here asserts timing.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "sim/arm/sim_arm.hpp"
#include "tests/support/closed_loop.hpp"
#include "tests/support/nmpc_access.hpp"
#include "tests/support/robot_config.hpp"
#include "tests/support/workload.hpp"

namespace sai::rt::nmpc {
namespace {

NmpcParams fast_params() {
  NmpcParams p;
  p.ph = 10;
  p.ch = 5;
  p.time_budget_ms = 0;  // deterministic: evaluation cap only
  p.max_iterations = 15;
  return p;
}

struct LoopRun {
  ClosedLoopResult result;
  double mean_evals = 0;
  FailureReason last_failure = FailureReason::kNone;
  std::string last_failure_reason;
  int time_cap_hits = 0;
};

LoopRun run(const robot::RobotModel& robot, const Scene& scene, const NmpcParams& p,
            double clearance_dt = 0.002) {
  std::int64_t now = 1'000'000'000;
  std::vector<std::unique_ptr<sim::SimArm>> sims;
  std::vector<std::unique_ptr<NmpcPlanner>> planners;
  std::vector<ClosedLoopArm> arms;
  for (int a = 0; a < static_cast<int>(robot.arms.size()); ++a) {
    sims.push_back(std::make_unique<sim::SimArm>(robot.arms[static_cast<std::size_t>(a)],
                                                 sim::SimArmParams{}, [&now] { return now; }));
    sims.back()->set_position(scene.start[static_cast<std::size_t>(a)]);
    planners.push_back(std::make_unique<NmpcPlanner>(robot, a, p));
    for (const auto& g : scene.geometry) planners.back()->add_static_geometry(g);
  }
  if (planners.size() == 2) {
    planners[0]->connect_peer(*planners[1]);
    planners[1]->connect_peer(*planners[0]);
  }
  for (std::size_t a = 0; a < sims.size(); ++a) arms.push_back({sims[a].get(), planners[a].get()});
  ClearanceMonitor monitor(robot);
  for (const auto& g : scene.geometry) monitor.add_geometry(g);
  ClosedLoopOptions opt;
  opt.th = p.th;
  opt.clearance_dt = clearance_dt;
  LoopRun r;
  opt.iterations = [&r](int, Planner& pl) {
    const auto& st = static_cast<NmpcPlanner&>(pl).last_stats();
    r.time_cap_hits += st.time_capped ? 1 : 0;
    return st.evaluations;
  };
  r.result = run_closed_loop(robot, scene, arms, now, monitor, opt);
  r.last_failure_reason = planners[0]->failure_reason();
  double s = 0;
  for (int v : r.result.iterations) s += v;
  r.mean_evals =
      r.result.iterations.empty() ? 0 : s / static_cast<double>(r.result.iterations.size());
  r.last_failure = planners[0]->last_failure();
  return r;
}

Scene simple_scene(const robot::RobotModel& robot, const Eigen::Vector3d& offset, double duration) {
  Scene s;
  s.name = "test";
  s.duration_s = duration;
  s.planner_rate_hz = 20;
  for (const auto& a : robot.arms) s.start.push_back(a.home);
  kinematics::ChainState fk;
  robot.arms[0].chain.forward(robot.arms[0].home, fk);
  SceneGoal g;
  const Eigen::Vector3d p = fk.ee.translation() + offset;
  const Eigen::Quaterniond q(fk.ee.linear());
  g.pose.position = {p.x(), p.y(), p.z()};
  g.pose.orientation = {q.w(), q.x(), q.y(), q.z()};
  s.goals.push_back(g);
  return s;
}

Eigen::Vector3d home_ee(const robot::ArmModel& arm) {
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  return fk.ee.translation();
}

// Issue 20 §2: every fourth scene is a shelf (two thin boards above and below the way to the
// goal), every fourth an open box (a thin floor and two thin walls around the goal), the rest one
// or two spheres / boxes near the straight line; clearance is measured at every servo cycle.
TEST(NmpcLoop, RandomScenesNeverViolateThreshold) {
  auto robot = test::config_robot("jaco2.yaml");
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d e = home_ee(robot.arms[0]);
  NmpcParams p = fast_params();
  p.ph = 6;
  p.ch = 3;
  p.max_iterations = 10;
  ClearanceMonitor probe(robot);
  // 50 scenes; the generator's first 10 under SAI_TEST_REDUCED=1 (the ASan and qemu stages:
  // 30 s of this binary's 241 s under ASan).
  const int count = test::workload("NmpcLoop: 10 of the 50 random scenes", 50, 10);
  int scenes = 0;
  int moved = 0;
  int thin = 0;
  auto box = [](Obstacle& o, const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
    o.shape = ObstacleShape::kBox;
    o.position = {c.x(), c.y(), c.z()};
    o.size = {size.x(), size.y(), size.z()};
  };
  while (scenes < count) {
    const Eigen::Vector3d off(0.25 * u(rng), 0.25 * u(rng), 0.15 * u(rng));
    Scene s = simple_scene(robot, off, 1.0);
    const Eigen::Vector3d goal = e + off;
    const Eigen::Vector3d mid = e + 0.5 * off;
    const int kind = scenes % 4;
    if (kind == 1) {
      // Shelf: boards 0.01 m thick, 0.12-0.2 m above and below the middle of the way.
      s.obstacles.count = 2;
      const double gap = 0.12 + 0.08 * std::abs(u(rng));
      const Eigen::Vector3d board(0.3, 0.3, 0.01);
      box(s.obstacles.items[0], mid + Eigen::Vector3d(0.05 * u(rng), 0.05 * u(rng), gap), board);
      box(s.obstacles.items[1], mid + Eigen::Vector3d(0.05 * u(rng), 0.05 * u(rng), -gap), board);
    } else if (kind == 3) {
      // Open box around the goal: a floor 0.1-0.16 m below it, walls 0.14-0.2 m to either side
      // (along x or y), all 0.01 m thick.
      s.obstacles.count = 3;
      const double below = 0.1 + 0.06 * std::abs(u(rng));
      const double side = 0.14 + 0.06 * std::abs(u(rng));
      const bool along_x = u(rng) > 0.0;
      const Eigen::Vector3d wall_off =
          along_x ? Eigen::Vector3d(side, 0, 0) : Eigen::Vector3d(0, side, 0);
      const Eigen::Vector3d wall =
          along_x ? Eigen::Vector3d(0.01, 0.3, 0.2) : Eigen::Vector3d(0.3, 0.01, 0.2);
      box(s.obstacles.items[0], goal + Eigen::Vector3d(0, 0, -below), {0.3, 0.3, 0.01});
      box(s.obstacles.items[1], goal + wall_off + Eigen::Vector3d(0, 0, 0.1 - below), wall);
      box(s.obstacles.items[2], goal - wall_off + Eigen::Vector3d(0, 0, 0.1 - below), wall);
    } else {
      // One or two obstacles near the straight line to the goal.
      const int n = 1 + (scenes % 2);
      s.obstacles.count = n;
      for (int i = 0; i < n; ++i) {
        auto& o = s.obstacles.items[static_cast<std::size_t>(i)];
        const double f = 0.3 + 0.4 * (0.5 + 0.5 * u(rng));
        const Eigen::Vector3d c =
            e + f * off + Eigen::Vector3d(0.08 * u(rng), 0.08 * u(rng), 0.08 * u(rng));
        o.position = {c.x(), c.y(), c.z()};
        if ((scenes + i) % 3 == 0) {
          o.shape = ObstacleShape::kBox;
          o.size = {0.06 + 0.04 * std::abs(u(rng)), 0.06, 0.06 + 0.04 * std::abs(u(rng))};
        } else {
          o.shape = ObstacleShape::kSphere;
          o.size = {0.03 + 0.03 * std::abs(u(rng)), 0, 0};
        }
      }
    }
    std::vector<hal::JointArray> q(1);
    for (std::size_t j = 0; j < 7; ++j) q[0][j] = robot.arms[0].home[j];
    if (probe.min_distance(q, s.obstacles, 0.0) < p.th + 0.03) continue;  // start must be safe
    ++scenes;
    thin += kind == 1 || kind == 3 ? 1 : 0;
    const LoopRun r = run(robot, s, p, 0.001);
    EXPECT_GE(r.result.min_clearance_m, 0.0) << "scene " << scenes << " kind " << kind;
    EXPECT_FALSE(r.result.faulted) << "scene " << scenes;
    if (!r.result.goals.empty() && r.result.goals[0].length_m > 0.02) ++moved;
  }
  std::cout << "moved in " << moved << " of " << count << " scenes (" << thin
            << " shelves / open boxes)\n";
  EXPECT_GE(thin, 2 * count / 5);  // every second scene is a shelf or an open box
  EXPECT_GT(moved, count / 2);     // the planner does move toward the goals, not just stand still
}

// Issue 20 §2: MBM cage-1 with the capsule model went 1.9 mm inside TH at t = 0.4 s: the check's
// samples (0.1 s apart) all cleared TH (plan min sd 26 mm) while the arm, sweeping past the cage
// bars between two samples, came to 18.1 mm. The continuous check rejects those plans.
TEST(NmpcLoop, MbmCage1KeepsTheClearanceBetweenCheckSamples) {
  auto robot = test::config_robot("panda.yaml");
  ASSERT_TRUE(robot.arms[0].use_collision_model(robot::CollisionModel::kCapsules).has_value());
  const std::string file = std::string(SAI_CONFIG_DIR "/scenes/mbm/cage-1.yaml");
  auto scene = load_scene(file, robot);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  scene->duration_s = 0.8;  // the violation was at 0.29-0.45 s
  auto p = params_for(robot, &scene->source);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  p->time_budget_ms = 0;
  const LoopRun r = run(robot, *scene, *p, 0.001);
  EXPECT_GE(r.result.min_clearance_m, 0.0);
  EXPECT_FALSE(r.result.faulted);
  ASSERT_FALSE(r.result.goals.empty());
  EXPECT_GT(r.result.goals[0].length_m, 0.05);  // it does move
}

// Dual arm (movo-dual, first goals): each arm's check sees the other arm's bodies move along its
// prediction. With a peer speed bound from vel_max the continuous check rejected most steps there
// (1402 failed steps, the arms held on stale predictions and came 7.7 cm inside TH); the bound
// from the peer's predicted joint speeds keeps both moving and clear.
TEST(NmpcLoop, DualArmKeepsClearanceAndMoves) {
  auto robot = test::config_robot("movo.yaml");
  const std::string file = std::string(SAI_CONFIG_DIR "/scenes/movo-dual.yaml");
  auto scene = load_scene(file, robot);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  scene->duration_s = 2.0;
  auto p = params_for(robot, &scene->source);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  p->time_budget_ms = 0;
  const LoopRun r = run(robot, *scene, *p, 0.002);
  EXPECT_GE(r.result.min_clearance_m, 0.0);
  EXPECT_FALSE(r.result.faulted);
  EXPECT_LT(r.result.plan_failures, r.result.plan_steps / 10);
  ASSERT_FALSE(r.result.goals.empty());
  for (const auto& g : r.result.goals) EXPECT_GT(g.length_m, 0.05) << "arm " << g.arm;
}

TEST(NmpcLoop, WarmStartNeedsFewerEvaluationsThanCold) {
  auto robot = test::config_robot("jaco2.yaml");
  Scene s = simple_scene(robot, {0.1, 0.2, 0.1}, 1.5);
  NmpcParams p = fast_params();
  p.max_iterations = 60;
  p.ftol_rel = 1e-8;
  p.warm_start = true;
  const LoopRun warm = run(robot, s, p);
  p.warm_start = false;
  const LoopRun cold = run(robot, s, p);
  EXPECT_LT(warm.mean_evals, cold.mean_evals);
  EXPECT_GT(warm.result.goals[0].length_m, 0.05);
}

TEST(NmpcLoop, RestorationMakesAnInfeasibleGuessFeasible) {
  auto robot = test::config_robot("jaco2.yaml");
  const auto& arm = robot.arms[0];
  NmpcParams p = fast_params();
  NmpcPlanner planner(robot, 0, p);
  NmpcPlannerTestAccess t(planner);
  const Eigen::Vector3d e = home_ee(arm);
  ObstacleSet obs;
  obs.count = 1;
  obs.items[0].shape = ObstacleShape::kSphere;
  obs.items[0].position = {e.x(), e.y() - 0.15, e.z()};
  obs.items[0].size = {0.05, 0, 0};
  // Guess: drive the hand straight into the sphere (velocity toward -y via joint 1).
  GoalPose g;
  g.position = {e.x(), e.y() - 0.3, e.z()};
  std::vector<double> guess(static_cast<std::size_t>(planner.variables()), 0.0);
  for (int k = 0; k < p.ch; ++k) guess[static_cast<std::size_t>(k * 7)] = -0.5;
  for (double sign : {-1.0, 1.0}) {
    for (int k = 0; k < p.ch; ++k) guess[static_cast<std::size_t>(k * 7)] = 0.5 * sign;
    t.prepare(arm.home, std::vector<double>(7, 0.0), g, obs, 0, guess);
    if (t.max_violation(t.guess().data()) > 0.0) break;
  }
  ASSERT_GT(t.max_violation(t.guess().data()), 0.0) << "the guess must be infeasible";
  ASSERT_TRUE(t.restore());
  EXPECT_LE(t.max_violation(t.guess().data()), 0.0);
  double sd = 0;
  EXPECT_TRUE(t.check(t.guess().data(), sd)) << sd;
}

TEST(NmpcLoop, DynamicObstacleCrossingKeepsClearance) {
  auto robot = test::config_robot("jaco2.yaml");
  const Eigen::Vector3d e = home_ee(robot.arms[0]);
  Scene s = simple_scene(robot, {0.0, -0.2, 0.0}, 8.0);
  NmpcParams p = fast_params();
  p.th = 0.05;
  // A sphere falls through the goal while the arm holds it.
  s.obstacles.count = 1;
  auto& o = s.obstacles.items[0];
  o.shape = ObstacleShape::kSphere;
  o.size = {0.05, 0, 0};
  o.position = {e.x(), e.y() - 0.2, e.z() + 0.35};
  o.velocity = {0, 0, -0.06};
  const LoopRun r = run(robot, s, p);
  EXPECT_GE(r.result.min_clearance_m, 0.0);
  EXPECT_FALSE(r.result.faulted);
}

TEST(NmpcLoop, PandaNeverLeavesItsJointLimits) {
  auto robot = test::config_robot("panda.yaml");
  Scene s = simple_scene(robot, {0.0, 0.0, 0.0}, 4.0);
  s.goals[0].pose.position = {0.75, 0.0, 0.25};  // stretches joint 4 toward its limit
  SceneGoal g2 = s.goals[0];
  g2.t = 2.0;
  g2.pose.position = {0.0, 0.6, 0.4};
  s.goals.push_back(g2);
  const LoopRun r = run(robot, s, fast_params());
  ASSERT_EQ(r.result.goals.size(), 2u);
  EXPECT_GT(r.result.goals[0].length_m, 0.05);
  EXPECT_GT(r.result.goals[1].length_m, 0.05);
  EXPECT_FALSE(r.result.limit_violation);
  EXPECT_FALSE(r.result.faulted);
}

TEST(NmpcLoop, GoalInsideObstacleEndsInSafeHold) {
  auto robot = test::config_robot("jaco2.yaml");
  Scene s = simple_scene(robot, {0.0, -0.25, 0.0}, 2.0);
  // First a reachable goal (the arm moves), then one inside a box.
  SceneGoal reachable = simple_scene(robot, {0.05, 0.05, 0.0}, 1.0).goals[0];
  s.goals[0].t = 0.5;
  s.goals.insert(s.goals.begin(), reachable);
  const auto& gp = s.goals[1].pose.position;
  s.obstacles.count = 1;
  auto& o = s.obstacles.items[0];
  o.shape = ObstacleShape::kBox;
  o.size = {0.1, 0.1, 0.1};
  o.position = {gp[0], gp[1], gp[2]};
  const LoopRun r = run(robot, s, fast_params());
  ASSERT_EQ(r.result.final_state.size(), 1u);
  EXPECT_EQ(r.result.final_state[0], SafetyState::kHold);
  EXPECT_EQ(r.result.final_reason[0], Reason::kPlannerFailure);
  EXPECT_EQ(r.last_failure, FailureReason::kGoalInCollision);
  EXPECT_EQ(r.last_failure_reason, "goal-in-collision");
  EXPECT_GE(r.result.min_clearance_m, 0.0);
  EXPECT_FALSE(r.result.faulted);
}

// Issue 20 §1: the evaluation budget decides the trajectory, the time cap (CPU time) is only a
// safety net. The static-obstacle scene (shortened) with its shipped parameters runs
// bit-identically twice without the cap, and with the default cap gives the same trajectory
// whenever no step hit it (a step could only if the VM took CPU time from the thread; then only
// the count is reported, nothing is asserted).
TEST(NmpcLoop, EvaluationBudgetDecidesTheTrajectoryNotTheClock) {
  auto robot = test::config_robot("jaco2.yaml");
  const std::filesystem::path file = SAI_CONFIG_DIR "/scenes/static-obstacle.yaml";
  auto scene = load_scene(file, robot);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  auto params = NmpcPlanner::params_for(robot, &file);
  ASSERT_TRUE(params.has_value()) << params.error().message;
  EXPECT_GT(params->time_budget_ms, 20.0) << "the shipped cap must be a safety cap";
  Scene s = *scene;
  // 3 s of the scene; 1.5 s under SAI_TEST_REDUCED=1 (the ASan and qemu stages: these three
  // runs took 107 s under ASan): the same planner steps, fewer of them.
  s.duration_s = test::workload("NmpcLoop: 1.5 of the 3 s of static-obstacle", 3.0, 1.5);
  NmpcParams p = *params;
  p.time_budget_ms = 0;
  const LoopRun a = run(robot, s, p);
  const LoopRun b = run(robot, s, p);
  EXPECT_EQ(a.result.trajectory_hash, b.result.trajectory_hash);
  EXPECT_EQ(a.result.plan_failures, b.result.plan_failures);
  EXPECT_EQ(a.time_cap_hits, 0);
  ASSERT_FALSE(a.result.goals.empty());
  EXPECT_GT(a.result.goals[0].length_m, 0.05);
  const LoopRun c = run(robot, s, *params);
  if (c.time_cap_hits == 0) {
    EXPECT_EQ(c.result.trajectory_hash, a.result.trajectory_hash);
  } else {
    std::cout << "[ note ] " << c.time_cap_hits << " step(s) hit the time cap\n";
  }
}

// A cap that every step hits is reported as such (time_capped in the step's stats).
TEST(NmpcLoop, HittingTheTimeCapIsCounted) {
  auto robot = test::config_robot("jaco2.yaml");
  Scene s = simple_scene(robot, {0.1, 0.2, 0.1}, 0.5);
  NmpcParams p = fast_params();
  p.time_budget_ms = 1e-3;  // 1 us: every solve runs past it
  const LoopRun r = run(robot, s, p);
  EXPECT_GT(r.result.plan_steps, 0);
  EXPECT_EQ(r.time_cap_hits, r.result.plan_steps);
}

}  // namespace
}  // namespace sai::rt::nmpc

namespace sai::rt::nmpc {
namespace {

// The far-goals bug: with the Table 4.2 weights the final orientation error was 0.05-0.1
// (|Pi_d xi|^2) on every far goal. With the solver scaling and far-goals.yaml's weights, the
// first two far goals (6 s each, the start orientation kept) end below 1e-3 in |Pi_d xi|^2 and
// below 1 cm in position. Evaluation cap only (no wall-clock budget): deterministic.
TEST(NmpcLoop, FarGoalsOrientationConverges) {
  auto robot = test::config_robot("jaco2.yaml");
  const std::filesystem::path file = SAI_CONFIG_DIR "/scenes/far-goals.yaml";
  auto scene = load_scene(file, robot);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  auto params = NmpcPlanner::params_for(robot, &file);
  ASSERT_TRUE(params.has_value()) << params.error().message;
  NmpcParams p = *params;
  p.time_budget_ms = 0;
  Scene s = *scene;
  // The first two far goals; the first one only under SAI_TEST_REDUCED=1 (the ASan and qemu
  // stages: the two took 90 s under ASan).
  const int goals = test::workload("NmpcLoop: 1 of the 2 far goals", 2, 1);
  s.goals.resize(static_cast<std::size_t>(goals));
  s.duration_s = 6.0 * goals;
  const auto r = run(robot, s, p);
  ASSERT_EQ(r.result.goals.size(), static_cast<std::size_t>(goals));
  for (const auto& g : r.result.goals) {
    EXPECT_LT(g.quat_sq_err, 1e-3);
    EXPECT_LT(g.pos_sq_err, 1e-4);
    EXPECT_TRUE(g.success);
    // Time to goal (sai-bench's time_to_goal_s): within the goal's 6-s segment, not at its start
    // (the far goals are > 30 cm away).
    EXPECT_GT(g.time_to_goal_s, 0.5);
    EXPECT_LT(g.time_to_goal_s, 6.0);
  }
  EXPECT_GT(r.result.mean_time_to_goal(), 0.5);
  EXPECT_GE(r.result.min_clearance_m, 0.0);
}

}  // namespace
}  // namespace sai::rt::nmpc
