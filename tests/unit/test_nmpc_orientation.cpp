// NMPC-MP orientation convergence (issue 20, blocking issue 16's pour with NMPC). The stall seen
// in the MBM scenes (position within 5-8 mm, orientation 0.31-0.40 rad after 10 s) is no stall but
// a slow exponential: with Table 4.2's weights the orientation term Q_quat |Pi_d xi|^2 =
// Q_quat sin^2(theta/2) ~ Q_quat theta^2 / 4 (0.1 per stage, 10 at ph) is weak against R = 2 on
// every joint velocity, so the optimum of eq. 4.51 turns the hand at ~theta / 6 s (time constant
// ~6 s; docs/nmpc.md "Weights"). The gradient is right (finite differences below) and does not
// vanish near the goal (it is linear in theta there); the weights are the cause. The robot YAMLs
// therefore set q_quat 2, pf_quat 20, r 0.2 (the weights the shipped Jaco2 scenes already used),
// and these tests run each robot's own parameters (params_for) on a free-space goal that needs
// only a rotation: about the tool axis and about a horizontal axis.
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "shared/robot/robot_model.hpp"
#include "tests/support/finite_difference.hpp"
#include "tests/support/nmpc_access.hpp"
#include "tests/support/robot_config.hpp"
#include "tests/support/workload.hpp"

namespace sai::rt::nmpc {
namespace {

// The home TCP position with the home orientation turned by `angle` about `axis` (tool frame if
// `tool_frame`, else world frame).
GoalPose rotated_goal(const robot::ArmModel& arm, const Eigen::Vector3d& axis, double angle,
                      bool tool_frame, Eigen::Quaterniond& xi_goal) {
  kinematics::ChainState fk;
  arm.chain.forward(arm.home, fk);
  const Eigen::AngleAxisd rot(angle, axis.normalized());
  xi_goal = tool_frame ? Eigen::Quaterniond(fk.ee.linear() * rot)
                       : Eigen::Quaterniond(rot.toRotationMatrix() * fk.ee.linear());
  GoalPose g;
  const Eigen::Vector3d p = fk.ee.translation();
  g.position = {p.x(), p.y(), p.z()};
  g.orientation = {xi_goal.w(), xi_goal.x(), xi_goal.y(), xi_goal.z()};
  return g;
}

struct Outcome {
  int steps = -1;          // planner steps until the angle is < 0.05 rad; -1: never
  double angle_end = 0.0;  // rad, after the last step
  double pos_end = 0.0;    // m
};

// Kinematic closed loop at 100 Hz: plan, execute u_0 for 10 ms, repeat (the executed velocity is
// the next step's commanded velocity).
Outcome run_loop(const robot::RobotModel& model, const NmpcParams& p, const GoalPose& g,
                 const Eigen::Quaterniond& xi_goal, int max_steps) {
  const auto& arm = model.arms[0];
  NmpcPlanner planner(model, 0, p);
  const int n = arm.chain.dof();
  hal::JointArray q{};
  for (int j = 0; j < n; ++j)
    q[static_cast<std::size_t>(j)] = arm.home[static_cast<std::size_t>(j)];
  ServoSnapshot st;
  st.dof = n;
  ObstacleSet none;
  const Eigen::Vector3d p_goal(g.position[0], g.position[1], g.position[2]);
  kinematics::ChainState fk;
  Outcome out;
  for (int step = 0; step < max_steps; ++step) {
    st.position = q;
    PlannerInput in;
    in.now_ns = static_cast<std::int64_t>(step) * 10'000'000;
    in.state = &st;
    in.goal = &g;
    in.obstacles = &none;
    Plan plan;
    const PlanStatus s = planner.plan(in, plan);
    EXPECT_NE(s, PlanStatus::kFailed)
        << "step " << step << ": " << to_string(planner.last_stats().failure);
    if (s == PlanStatus::kFailed) return out;
    for (int j = 0; j < n; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      q[jj] += plan.velocity[0][jj] * 0.01;
      st.command[jj] = plan.velocity[0][jj];
    }
    arm.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(n)), fk);
    out.angle_end = Eigen::Quaterniond(fk.ee.linear()).angularDistance(xi_goal);
    out.pos_end = (fk.ee.translation() - p_goal).norm();
    if (out.steps < 0 && out.angle_end < 0.05) out.steps = step + 1;
  }
  return out;
}

struct Case {
  const char* robot;
  Eigen::Vector3d axis;
  double angle;
  bool tool_frame;
  const char* what;
};

const Case kCases[] = {
    {"panda.yaml", Eigen::Vector3d::UnitZ(), 1.2, true, "panda, 1.2 rad about the tool axis"},
    {"panda.yaml", Eigen::Vector3d::UnitY(), 0.8, false, "panda, 0.8 rad about world y"},
    {"jaco2.yaml", Eigen::Vector3d::UnitZ(), 1.5, true, "jaco2, 1.5 rad about the tool axis"},
    {"jaco2.yaml", Eigen::Vector3d::UnitX(), 0.6, false, "jaco2, 0.6 rad about world x"},
};

// 400 planner steps = 4 s at 100 Hz, one horizon (ph * ts).
constexpr int kMaxSteps = 400;

// The cases a test runs: all four, or under SAI_TEST_REDUCED=1 (the ASan and qemu stages, where
// these 3200 closed-loop NMPC solves took 146 s under ASan) one per robot and per frame: Panda
// about its tool axis, Jaco2 about world x.
std::vector<Case> cases() {
  return test::workload<std::vector<Case>>("NmpcOrientation: 2 of the 4 rotations",
                                           {std::begin(kCases), std::end(kCases)},
                                           {kCases[0], kCases[3]});
}

TEST(NmpcOrientation, RobotWeightsConvergeARotationWithinOneHorizon) {
  for (const auto& c : cases()) {
    auto model = test::config_robot(c.robot);
    auto p = params_for(model);
    ASSERT_TRUE(p.has_value()) << p.error().message;
    p->time_budget_ms = 0;  // the evaluation budget decides, as in every test
    Eigen::Quaterniond xi_goal;
    const GoalPose g = rotated_goal(model.arms[0], c.axis, c.angle, c.tool_frame, xi_goal);
    const Outcome o = run_loop(model, *p, g, xi_goal, kMaxSteps);
    std::cout << "[ orientation ] " << c.what << ", robot weights: < 0.05 rad after " << o.steps
              << " steps; after " << kMaxSteps << ": " << o.angle_end << " rad, " << o.pos_end * 1e3
              << " mm\n";
    EXPECT_GT(o.steps, 0) << c.what << ": not within 0.05 rad after " << kMaxSteps << " steps (end "
                          << o.angle_end << " rad)";
    // Turning the hand moves the TCP (the wrist is not on the tool axis); it stays near the goal.
    EXPECT_LT(o.pos_end, 0.01) << c.what;
  }
}

// The diagnosis: the same goals with Table 4.2's weights (NmpcParams defaults) are still far off
// after the same steps, and the error falls only by ~exp(-4 s / tau) with tau ~ 6 s.
TEST(NmpcOrientation, Table42WeightsTurnTheHandWithASixSecondTimeConstant) {
  for (const auto& c : cases()) {
    auto model = test::config_robot(c.robot);
    NmpcParams p;  // Table 4.2
    p.time_budget_ms = 0;
    Eigen::Quaterniond xi_goal;
    const GoalPose g = rotated_goal(model.arms[0], c.axis, c.angle, c.tool_frame, xi_goal);
    const Outcome o = run_loop(model, p, g, xi_goal, kMaxSteps);
    std::cout << "[ orientation ] " << c.what << ", Table 4.2: after " << kMaxSteps << " steps "
              << o.angle_end << " rad (of " << c.angle << ")\n";
    EXPECT_LT(o.steps, 0) << c.what;
    EXPECT_GT(o.angle_end, 0.3 * c.angle) << c.what;
  }
}

// The orientation gradient with the robot weights near the goal (0.05-0.2 rad left): analytic
// (eq. 4.56) against central differences, and it does not vanish there (no flat region that
// would stall SLSQP short of the goal).
TEST(NmpcOrientation, GradientNearTheGoalMatchesFiniteDifferencesAndScalesWithTheError) {
  auto model = test::config_robot("panda.yaml");
  auto p = params_for(model);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  p->ph = 8;
  p->ch = 4;
  NmpcPlanner planner(model, 0, *p);
  NmpcPlannerTestAccess t(planner);
  const std::vector<double> v0(7, 0.0);
  const int n = planner.variables();
  std::vector<double> zero(static_cast<std::size_t>(n), 0.0);
  double prev_norm = 0.0;
  for (double angle : {0.05, 0.1, 0.2}) {
    Eigen::Quaterniond xi_goal;
    const GoalPose g = rotated_goal(model.arms[0], Eigen::Vector3d::UnitZ(), angle, true, xi_goal);
    t.prepare(model.arms[0].home, v0, g, ObstacleSet{}, 0);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> dist(-0.02, 0.02);
    std::vector<double> x(static_cast<std::size_t>(n));
    for (auto& v : x) v = dist(rng);
    std::vector<double> gr(x.size());
    t.cost(x.data(), gr.data());
    const auto cost = [&](const std::vector<double>& v) { return t.cost(v.data(), nullptr); };
    for (int i = 0; i < n; ++i) {
      const double fd = test::central_difference(cost, x, static_cast<std::size_t>(i));
      EXPECT_NEAR(gr[static_cast<std::size_t>(i)], fd, 1e-7 + 1e-5 * std::abs(fd))
          << "angle " << angle << " var " << i;
    }
    // At U = 0 the gradient is the pull towards the goal: proportional to the error.
    std::vector<double> g0(x.size());
    t.cost(zero.data(), g0.data());
    double norm = 0.0;
    for (double v : g0) norm += v * v;
    norm = std::sqrt(norm);
    EXPECT_GT(norm, 1.0 * angle) << "angle " << angle;
    if (prev_norm > 0.0) {
      EXPECT_GT(norm, 1.6 * prev_norm) << "angle " << angle;
    }
    prev_norm = norm;
  }
}

}  // namespace
}  // namespace sai::rt::nmpc
