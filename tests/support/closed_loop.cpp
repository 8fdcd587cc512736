#include "tests/support/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>

#include "rt/plan/planner_thread.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::rt::nmpc {

double ClosedLoopResult::mean_time_to_goal() const {
  double sum = 0.0;
  int n = 0;
  for (const auto& g : goals) {
    if (!g.success || g.time_to_goal_s < 0.0) continue;
    sum += g.time_to_goal_s;
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

double ClosedLoopResult::success_rate() const {
  if (goals.empty()) return 0.0;
  int ok = 0;
  for (const auto& g : goals) ok += g.success ? 1 : 0;
  return static_cast<double>(ok) / static_cast<double>(goals.size());
}

double ClosedLoopResult::mean_path_normalized() const {
  double s = 0.0;
  int n = 0;
  for (const auto& g : goals) {
    if (g.straight_m < 0.01) continue;
    s += g.path_normalized;
    ++n;
  }
  return n > 0 ? s / n : 0.0;
}

ClosedLoopResult run_closed_loop(const robot::RobotModel& robot, const Scene& scene,
                                 std::span<ClosedLoopArm> arms, std::int64_t& now_ns,
                                 ClearanceMonitor& monitor, const ClosedLoopOptions& options) {
  ClosedLoopResult res;
  const int na = static_cast<int>(arms.size());
  ServoOptions so = ServoOptions::from_config(robot.servo);
  const auto servo_period = static_cast<std::int64_t>(1e9 / so.rate_hz);
  const auto plan_period = static_cast<std::int64_t>(1e9 / scene.planner_rate_hz);
  std::vector<std::unique_ptr<ServoLoop>> loops;
  std::vector<std::unique_ptr<PlannerThread>> planners;
  for (int a = 0; a < na; ++a) {
    loops.push_back(std::make_unique<ServoLoop>(robot.arms[static_cast<std::size_t>(a)], so,
                                                *arms[static_cast<std::size_t>(a)].hal));
    PlannerThreadOptions po;
    po.rate_hz = scene.planner_rate_hz;
    planners.push_back(std::make_unique<PlannerThread>(
        *loops.back(), *arms[static_cast<std::size_t>(a)].planner, po));
  }
  const std::int64_t t0 = now_ns;
  for (auto& l : loops) {
    l->post_event(EventType::kEnable, now_ns);
    l->step(now_ns);
  }
  ObstacleSet obstacles = scene.obstacles;
  obstacles.stamp_ns = t0;
  std::vector<hal::JointArray> q(static_cast<std::size_t>(na));
  std::vector<Eigen::Vector3d> ee_prev(static_cast<std::size_t>(na));
  std::vector<int> cur_goal(static_cast<std::size_t>(na), -1);
  std::vector<GoalMetrics> seg(static_cast<std::size_t>(na));
  std::vector<SafetyState> prev_state(static_cast<std::size_t>(na), SafetyState::kDisabled);
  std::vector<bool> issued(scene.goals.size(), false);
  kinematics::ChainState fk;
  auto ee_of = [&](int a) {
    const auto& arm = robot.arms[static_cast<std::size_t>(a)];
    arm.chain.forward(std::span<const double>(q[static_cast<std::size_t>(a)].data(),
                                              static_cast<std::size_t>(arm.chain.dof())),
                      fk);
    return fk.ee;
  };
  auto close_segment = [&](int a) {
    const int gi = cur_goal[static_cast<std::size_t>(a)];
    if (gi < 0) return;
    const auto& g = scene.goals[static_cast<std::size_t>(gi)].pose;
    auto& m = seg[static_cast<std::size_t>(a)];
    const Eigen::Isometry3d e = ee_of(a);
    const Eigen::Vector3d pd(g.position[0], g.position[1], g.position[2]);
    const Eigen::Quaterniond qd = math::quaternion_from_wxyz(g.orientation);
    m.pos_sq_err = (e.translation() - pd).squaredNorm();
    const Eigen::Vector3d dq = math::quaternion_error(qd, Eigen::Quaterniond(e.linear()));
    m.quat_sq_err = dq.squaredNorm();
    m.path_normalized = m.straight_m >= 0.01 ? m.length_m / m.straight_m : 0.0;
    m.success = std::sqrt(m.pos_sq_err) <= scene.pos_tol &&
                (!scene.orientation || dq.norm() <= scene.ori_tol);
    res.goals.push_back(m);
    cur_goal[static_cast<std::size_t>(a)] = -1;
  };
  const auto end_ns = t0 + static_cast<std::int64_t>(scene.duration_s * 1e9);
  const auto clear_period =
      std::max<std::int64_t>(servo_period, static_cast<std::int64_t>(options.clearance_dt * 1e9));
  std::int64_t next_plan = t0;
  std::int64_t next_clear = t0;
  std::uint64_t hash = 14695981039346656037ULL;
  double vel_sum = 0.0;
  std::int64_t vel_n = 0;
  for (int a = 0; a < na; ++a) {
    q[static_cast<std::size_t>(a)] = loops[static_cast<std::size_t>(a)]->last_snapshot().position;
    ee_prev[static_cast<std::size_t>(a)] = ee_of(a).translation();
  }
  while (now_ns < end_ns) {
    now_ns += servo_period;
    const double t = 1e-9 * static_cast<double>(now_ns - t0);
    // Goals due now.
    for (std::size_t gi = 0; gi < scene.goals.size(); ++gi) {
      const auto& g = scene.goals[gi];
      const int a = g.arm;
      if (a >= na) continue;
      const auto tg = t0 + static_cast<std::int64_t>(g.t * 1e9);
      if (!issued[gi] && tg <= now_ns) {
        issued[gi] = true;
        close_segment(a);
        cur_goal[static_cast<std::size_t>(a)] = static_cast<int>(gi);
        auto& m = seg[static_cast<std::size_t>(a)];
        m = GoalMetrics{};
        m.arm = a;
        const Eigen::Vector3d pd(g.pose.position[0], g.pose.position[1], g.pose.position[2]);
        m.straight_m = (ee_of(a).translation() - pd).norm();
        GoalPose gp = g.pose;
        gp.stamp_ns = now_ns;
        planners[static_cast<std::size_t>(a)]->submit_goal(gp);
      }
    }
    if (now_ns >= next_plan) {
      next_plan += plan_period;
      for (int a = 0; a < na; ++a) {
        auto& p = *planners[static_cast<std::size_t>(a)];
        p.submit_obstacles(obstacles);
        timespec c0{};
        timespec c1{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        const std::int64_t w0 = realtime::monotonic_ns();
        const PlanStatus st = p.step(now_ns);
        const std::int64_t w1 = realtime::monotonic_ns();
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        if (st == PlanStatus::kNoGoal) continue;
        res.plan_ms.push_back(1e-6 * static_cast<double>(w1 - w0));
        res.plan_cpu_ms.push_back(1e-6 *
                                  static_cast<double>((c1.tv_sec - c0.tv_sec) * 1'000'000'000LL +
                                                      (c1.tv_nsec - c0.tv_nsec)));
        ++res.plan_steps;
        if (st == PlanStatus::kFailed) ++res.plan_failures;
        if (options.iterations) {
          res.iterations.push_back(
              options.iterations(a, *arms[static_cast<std::size_t>(a)].planner));
        }
      }
    }
    for (int a = 0; a < na; ++a) {
      auto& l = *loops[static_cast<std::size_t>(a)];
      l.step(now_ns);
      const auto& snap = l.last_snapshot();
      q[static_cast<std::size_t>(a)] = snap.position;
      const auto* bytes = reinterpret_cast<const unsigned char*>(snap.position.data());
      for (std::size_t b = 0; b < sizeof(snap.position); ++b) {
        hash = (hash ^ bytes[b]) * 1099511628211ULL;
      }
      const auto& arm = robot.arms[static_cast<std::size_t>(a)];
      const Eigen::Isometry3d pose = ee_of(a);
      const Eigen::Vector3d e = pose.translation();
      const int gi = cur_goal[static_cast<std::size_t>(a)];
      if (gi >= 0) {
        auto& m = seg[static_cast<std::size_t>(a)];
        m.length_m += (e - ee_prev[static_cast<std::size_t>(a)]).norm();
        if (m.time_to_goal_s < 0.0) {
          const auto& g = scene.goals[static_cast<std::size_t>(gi)];
          const Eigen::Vector3d pd(g.pose.position[0], g.pose.position[1], g.pose.position[2]);
          const bool ori_ok = !scene.orientation ||
                              math::quaternion_error(math::quaternion_from_wxyz(g.pose.orientation),
                                                     Eigen::Quaterniond(pose.linear()))
                                      .norm() <= scene.ori_tol;
          if ((e - pd).norm() <= scene.pos_tol && ori_ok) m.time_to_goal_s = t - g.t;
        }
      }
      ee_prev[static_cast<std::size_t>(a)] = e;
      double vs = 0.0;
      for (int j = 0; j < arm.chain.dof(); ++j) {
        vs += std::abs(snap.velocity[static_cast<std::size_t>(j)]);
        const auto& lim = arm.limits[static_cast<std::size_t>(j)];
        const double qj = snap.position[static_cast<std::size_t>(j)];
        if (!lim.continuous && (qj > lim.pos_max || qj < lim.pos_min)) res.limit_violation = true;
      }
      vel_sum += vs / arm.chain.dof();
      ++vel_n;
      if (l.state() == SafetyState::kFault) res.faulted = true;
      if (l.state() == SafetyState::kHold &&
          prev_state[static_cast<std::size_t>(a)] != SafetyState::kHold) {
        ++res.holds;
      }
      prev_state[static_cast<std::size_t>(a)] = l.state();
    }
    if (now_ns >= next_clear) {
      next_clear += clear_period;
      const double d = monitor.min_distance(q, obstacles, t);
      res.min_clearance_m = std::min(res.min_clearance_m, d - options.th);
      res.min_self_clearance_m = std::min(res.min_self_clearance_m, monitor.min_self_clearance(q));
      if (options.trace != nullptr) {
        std::fprintf(options.trace, "t %.3f clearance %.4f state %s\n", t, d - options.th,
                     to_string(loops[0]->state()));
      }
    }
  }
  for (int a = 0; a < na; ++a) close_segment(a);
  res.trajectory_hash = hash;
  res.mean_joint_velocity = vel_n > 0 ? vel_sum / static_cast<double>(vel_n) : 0.0;
  for (auto& l : loops) {
    res.final_state.push_back(l->state());
    res.final_reason.push_back(l->reason());
  }
  return res;
}

}  // namespace sai::rt::nmpc
