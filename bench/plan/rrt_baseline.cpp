#include "bench/plan/rrt_baseline.hpp"

#include <cmath>
#include <random>
#include <span>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/util/Console.h>
#pragma GCC diagnostic pop

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/guidance.hpp"
#include "rt/nmpc/ompl_seeded.hpp"
#include "rt/nmpc/self_collision.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::bench {

namespace ob = ompl::base;
namespace og = ompl::geometric;

std::vector<RrtGoalResult> run_rrtconnect(const robot::RobotModel& robot,
                                          const rt::nmpc::Scene& scene, const RrtOptions& options) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  rt::nmpc::seed_ompl_process(1);
  const auto& arm = robot.arms[0];
  const int n = arm.chain.dof();
  rt::nmpc::ClearanceMonitor monitor(robot);
  for (const auto& g : scene.geometry) monitor.add_geometry(g);
  std::vector<hal::JointArray> qbuf(robot.arms.size());
  for (std::size_t a = 0; a < robot.arms.size(); ++a) {
    for (std::size_t j = 0; j < scene.start[a].size(); ++j) qbuf[a][j] = scene.start[a][j];
  }
  auto clearance = [&](const double* q) {
    for (int j = 0; j < n; ++j) qbuf[0][static_cast<std::size_t>(j)] = q[j];
    return monitor.min_distance_arm(0, qbuf, scene.obstacles, 0.0) - options.th;
  };
  // The arm's self-collision pairs (robot YAML self_collision:), as NMPC-MP keeps them.
  const auto bodies = rt::nmpc::make_capsules(arm);
  const auto self_pairs = rt::nmpc::make_self_pairs(arm, bodies);
  kinematics::ChainState self_fk;
  auto self_clear = [&](const double* q) {
    if (self_pairs.empty()) return true;
    arm.chain.forward(std::span<const double>(q, static_cast<std::size_t>(n)), self_fk);
    const double margin = arm.self_collision.margin_m;
    return rt::nmpc::min_self_distance(self_fk, bodies, self_pairs, margin + 0.05) >= margin;
  };
  std::vector<RrtGoalResult> out;
  for (int rep = 0; rep < options.repeats; ++rep) {
    const std::uint32_t seed =
        static_cast<std::uint32_t>(options.seed + static_cast<unsigned>(rep));
    std::mt19937_64 rng(seed * 7919ULL + 7);
    std::vector<double> qs = scene.start[0];
    std::uint32_t goal_index = 0;
    for (const auto& sg : scene.goals) {
      if (sg.arm != 0) continue;
      RrtGoalResult r;
      const std::uint32_t goal_seed = seed * 1000003u + 2 * goal_index++;
      // Goal configuration: IK from the start, then random restarts, collision-free.
      std::vector<double> qg;
      for (int attempt = 0; attempt < 30 && qg.empty(); ++attempt) {
        std::vector<double> q = qs;
        if (attempt > 0) {
          std::uniform_real_distribution<double> u(-1.0, 1.0);
          for (int j = 0; j < n; ++j) q[static_cast<std::size_t>(j)] += 0.8 * u(rng);
        }
        if (rt::nmpc::solve_ik(arm, sg.pose, scene.orientation, q) && clearance(q.data()) >= 0.0 &&
            self_clear(q.data())) {
          qg = q;
        }
      }
      if (qg.empty()) {
        out.push_back(r);
        continue;
      }
      auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(n));
      ob::RealVectorBounds b(static_cast<unsigned>(n));
      rt::nmpc::joint_search_box(arm, qs, qg, b.low, b.high);
      space->setBounds(b);
      rt::nmpc::seed_samplers(*space, goal_seed);
      og::SimpleSetup ss(space);
      long checks = 0;
      ss.setStateValidityChecker([&](const ob::State* s) {
        ++checks;
        const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
        return clearance(v->values) >= 0.0 && self_clear(v->values);
      });
      ss.getSpaceInformation()->setStateValidityCheckingResolution(0.005);
      ob::ScopedState<> start(space);
      ob::ScopedState<> goal(space);
      for (int j = 0; j < n; ++j) {
        start[static_cast<unsigned>(j)] = qs[static_cast<std::size_t>(j)];
        goal[static_cast<unsigned>(j)] = qg[static_cast<std::size_t>(j)];
      }
      ss.setStartAndGoalStates(start, goal);
      ss.setPlanner(
          std::make_shared<rt::nmpc::SeededRrtConnect>(ss.getSpaceInformation(), goal_seed + 1));
      ss.setup();
      const std::int64_t t0 = realtime::monotonic_ns();
      // The first exact solution or the check budget; the wall clock only as a cap.
      const std::int64_t deadline = t0 + static_cast<std::int64_t>(options.timeout_s * 1e9);
      bool capped = false;
      const ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
          ob::PlannerTerminationCondition([&] {
            if (checks >= options.max_checks) return true;
            capped = capped || realtime::monotonic_ns() > deadline;
            return capped;
          }),
          ob::exactSolnPlannerTerminationCondition(ss.getProblemDefinition()));
      const ob::PlannerStatus st = ss.solve(ptc);
      r.checks = checks;
      r.capped = capped;
      r.q_goal = qg;
      bool solved = st == ob::PlannerStatus::EXACT_SOLUTION;
      const std::int64_t t1 = realtime::monotonic_ns();
      r.plan_ms = 1e-6 * static_cast<double>(t1 - t0);
      if (solved) {
        og::PathGeometric path = ss.getSolutionPath();
        path.interpolate(400);
        kinematics::ChainState fk;
        std::vector<double> q(static_cast<std::size_t>(n));
        Eigen::Vector3d prev = Eigen::Vector3d::Zero();
        double len = 0.0;
        double minc = 1e9;
        for (std::size_t i = 0; i < path.getStateCount(); ++i) {
          const auto* v = path.getState(i)->as<ob::RealVectorStateSpace::StateType>();
          for (int j = 0; j < n; ++j) q[static_cast<std::size_t>(j)] = v->values[j];
          arm.chain.forward(q, fk);
          if (i > 0) len += (fk.ee.translation() - prev).norm();
          prev = fk.ee.translation();
          minc = std::min(minc, clearance(q.data()));
        }
        arm.chain.forward(qs, fk);
        const Eigen::Vector3d pd(sg.pose.position[0], sg.pose.position[1], sg.pose.position[2]);
        const double straight = (fk.ee.translation() - pd).norm();
        r.path_normalized = straight > 0.01 ? len / straight : 0.0;
        arm.chain.forward(qg, fk);
        r.pos_sq_err = (fk.ee.translation() - pd).squaredNorm();
        const Eigen::Quaterniond qd = math::quaternion_from_wxyz(sg.pose.orientation);
        r.quat_sq_err =
            math::quaternion_error(qd, Eigen::Quaterniond(fk.ee.linear())).squaredNorm();
        r.min_clearance_m = minc;
        r.success = true;
        qs = qg;
      }
      out.push_back(r);
    }
  }
  return out;
}

}  // namespace sai::bench
