#include "rt/nmpc/guidance.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include <pthread.h>
#include <sched.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wshadow"
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#pragma GCC diagnostic pop

#include <Eigen/Cholesky>

#include "rt/nmpc/ompl_seeded.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::rt::nmpc {

namespace ob = ompl::base;
namespace og = ompl::geometric;

const char* to_string(GlobalPlannerKind k) {
  switch (k) {
    case GlobalPlannerKind::kRrtConnect:
      return "rrtconnect";
    case GlobalPlannerKind::kBitStar:
      return "bitstar";
  }
  return "unknown";
}

bool solve_ik(const robot::ArmModel& arm, const GoalPose& g, bool orientation,
              std::vector<double>& q) {
  const int n = arm.chain.dof();
  kinematics::ChainState fk;
  kinematics::Jacobian6 j(6, n);
  const Eigen::Vector3d pd(g.position[0], g.position[1], g.position[2]);
  const Eigen::Quaterniond qd = math::quaternion_from_wxyz(g.orientation);
  for (int it = 0; it < 300; ++it) {
    arm.chain.forward(q, fk);
    arm.chain.ee_jacobian(fk, j);
    const Eigen::Vector3d ep = pd - fk.ee.translation();
    Eigen::Vector3d eo = math::angular_error(qd, Eigen::Quaterniond(fk.ee.linear()));
    if (!orientation) eo.setZero();
    if (ep.norm() < 1e-5 && eo.norm() < 1e-4) return true;
    Eigen::Matrix<double, 6, 1> e;
    e << ep, eo;
    Eigen::Matrix<double, 6, 6> w = Eigen::Matrix<double, 6, 6>::Identity();
    if (!orientation) w.block<3, 3>(3, 3).setZero();
    const Eigen::MatrixXd jw = w * j;
    const Eigen::Matrix<double, 6, 6> a =
        jw * jw.transpose() + 1e-4 * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::VectorXd dqv = jw.transpose() * a.ldlt().solve(e);
    const double step = std::min(1.0, 0.5 / std::max(1e-9, dqv.cwiseAbs().maxCoeff()));
    for (int i = 0; i < n; ++i) {
      double v = q[static_cast<std::size_t>(i)] + step * dqv[i];
      const auto& l = arm.limits[static_cast<std::size_t>(i)];
      if (!l.continuous) v = std::clamp(v, l.pos_min + 0.02, l.pos_max - 0.02);
      q[static_cast<std::size_t>(i)] = v;
    }
  }
  return false;
}

void joint_search_box(const robot::ArmModel& arm, const std::vector<double>& qs,
                      const std::vector<double>& qg, std::vector<double>& low,
                      std::vector<double>& high) {
  const std::size_t n = static_cast<std::size_t>(arm.chain.dof());
  low.resize(n);
  high.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const auto& l = arm.limits[j];
    low[j] = l.continuous ? std::min(qs[j], qg[j]) - M_PI : l.pos_min;
    high[j] = l.continuous ? std::max(qs[j], qg[j]) + M_PI : l.pos_max;
  }
}

GuidanceOptions guidance_options(const NmpcParams& params, int arm) {
  GuidanceOptions o;
  o.planner = GlobalPlannerKind::kRrtConnect;
  o.timeout_s = params.guidance_timeout_s;
  o.max_checks = params.guidance_checks;
  o.clearance = params.th + params.inner_margin;
  o.seed = static_cast<std::uint32_t>(arm + 1);
  o.orientation = true;
  o.lockstep = false;
  return o;
}

GlobalGuidance::GlobalGuidance(const robot::RobotModel& robot, int arm, GuidanceOptions options)
    : robot_(robot), arm_(arm), options_(options), scratch_(std::make_unique<GuidancePath>()) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  seed_ompl_process(1);
  worker_ = std::thread([this] { run(); });
}

GlobalGuidance::~GlobalGuidance() { stop(); }

void GlobalGuidance::stop() {
  stop_.store(true, std::memory_order_release);
  kick_.fetch_add(1, std::memory_order_release);
  kick_.notify_one();
  if (worker_.joinable()) worker_.join();
}

void GlobalGuidance::add_static_geometry(const StaticGeometry& g) { extras_.push_back(g); }

std::uint64_t GlobalGuidance::request(std::span<const hal::JointArray> q, const GoalPose& goal,
                                      const ObstacleSet& obstacles, double age_s) noexcept {
  const std::uint64_t id = asked_.load(std::memory_order_relaxed) + 1;
  auto& r = requests_.write_buffer();
  r.id = id;
  r.arms = static_cast<int>(std::min<std::size_t>(q.size(), r.q.size()));
  for (int a = 0; a < r.arms; ++a)
    r.q[static_cast<std::size_t>(a)] = q[static_cast<std::size_t>(a)];
  r.goal = goal;
  r.obstacles = obstacles;
  r.age_s = age_s;
  requests_.publish();
  asked_.store(id, std::memory_order_release);
  kick_.fetch_add(1, std::memory_order_release);
  kick_.notify_one();
  return id;
}

const GuidancePath& GlobalGuidance::poll() noexcept {
  paths_.update();
  return paths_.read();
}

void GlobalGuidance::wait_idle() const {
  while (busy()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void GlobalGuidance::run() {
  // Normal priority: never an RT thread, even when created by one.
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  char name[16];
  std::snprintf(name, sizeof name, "sai-guide-%d", arm_);
  pthread_setname_np(pthread_self(), name);
  std::uint64_t answered = 0;
  int seen = kick_.load(std::memory_order_acquire);
  while (!stop_.load(std::memory_order_acquire)) {
    if (asked_.load(std::memory_order_acquire) == done_.load(std::memory_order_acquire)) {
      kick_.wait(seen, std::memory_order_acquire);
      seen = kick_.load(std::memory_order_acquire);
      continue;
    }
    const std::uint64_t upto = asked_.load(std::memory_order_acquire);
    requests_.update();
    const GuidanceRequest r = requests_.read();
    if (r.id != answered && r.id != 0) {
      if (options_.on_plan_start) options_.on_plan_start(r.id);
      plan_one(r, *scratch_);
      planned_.fetch_add(1, std::memory_order_relaxed);
      if (scratch_->ok) found_.fetch_add(1, std::memory_order_relaxed);
      paths_.write(*scratch_);
      answered = r.id;
    }
    done_.store(std::max(upto, r.id), std::memory_order_release);
  }
}

void GlobalGuidance::plan_one(const GuidanceRequest& r, GuidancePath& out) {
  const std::int64_t t0 = realtime::monotonic_ns();
  out = GuidancePath{};
  out.id = r.id;
  auto fail = [&](const char* why) {
    std::snprintf(out.reason, sizeof out.reason, "%s", why);
    out.ok = false;
    out.plan_ms = 1e-6 * static_cast<double>(realtime::monotonic_ns() - t0);
  };
  const auto& arm = robot_.arms[static_cast<std::size_t>(arm_)];
  const int n = arm.chain.dof();
  ClearanceMonitor monitor(robot_);
  for (const auto& g : extras_) monitor.add_geometry(g);
  std::vector<hal::JointArray> qbuf(robot_.arms.size());
  for (std::size_t a = 0; a < qbuf.size(); ++a) {
    if (static_cast<int>(a) < r.arms) qbuf[a] = r.q[a];
  }
  const hal::JointArray q_start = r.q[static_cast<std::size_t>(arm_)];
  auto sd = [&](const double* q) {
    for (int j = 0; j < n; ++j)
      qbuf[static_cast<std::size_t>(arm_)][static_cast<std::size_t>(j)] = q[j];
    const double world = monitor.min_distance_arm(arm_, qbuf, r.obstacles, r.age_s);
    // Self pairs: their distance beyond margin_m counts like the world clearance beyond 0.
    return std::min(world, monitor.min_self_clearance(qbuf) + options_.clearance);
  };
  std::vector<double> qs(q_start.begin(), q_start.begin() + n);
  // A start closer than the wanted clearance (an obstacle came near) keeps its own clearance.
  const double sd_start = sd(qs.data());
  const double need = std::min(options_.clearance, sd_start - 1e-4);
  if (need < 0.0) return fail("start-in-collision");
  // Goal configuration.
  std::vector<double> qg;
  std::mt19937_64 rng(r.id * 7919 + 17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int attempt = 0; attempt <= options_.ik_restarts && qg.empty(); ++attempt) {
    std::vector<double> q = qs;
    if (attempt > 0) {
      for (int j = 0; j < n; ++j) {
        const auto& l = arm.limits[static_cast<std::size_t>(j)];
        q[static_cast<std::size_t>(j)] =
            l.continuous ? q[static_cast<std::size_t>(j)] + 1.2 * u(rng)
                         : 0.5 * (l.pos_min + l.pos_max) + 0.45 * (l.pos_max - l.pos_min) * u(rng);
      }
    }
    if (solve_ik(arm, r.goal, options_.orientation, q) && sd(q.data()) >= need) qg = q;
  }
  if (qg.empty()) return fail("goal-ik");
  auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(n));
  ob::RealVectorBounds b(static_cast<unsigned>(n));
  joint_search_box(arm, qs, qg, b.low, b.high);
  space->setBounds(b);
  const std::uint32_t seed = options_.seed ^ static_cast<std::uint32_t>(r.id * 2654435761u);
  seed_samplers(*space, seed);
  og::SimpleSetup ss(space);
  long checks = 0;
  ss.setStateValidityChecker([&](const ob::State* s) {
    ++checks;
    return sd(s->as<ob::RealVectorStateSpace::StateType>()->values) >= need;
  });
  ss.getSpaceInformation()->setStateValidityCheckingResolution(options_.check_resolution);
  ob::ScopedState<> start(space);
  ob::ScopedState<> goal(space);
  for (int j = 0; j < n; ++j) {
    start[static_cast<unsigned>(j)] = qs[static_cast<std::size_t>(j)];
    goal[static_cast<unsigned>(j)] = qg[static_cast<std::size_t>(j)];
  }
  ss.setStartAndGoalStates(start, goal);
  if (options_.planner == GlobalPlannerKind::kBitStar) {
    ss.setPlanner(std::make_shared<og::BITstar>(ss.getSpaceInformation()));
  } else {
    ss.setPlanner(std::make_shared<SeededRrtConnect>(ss.getSpaceInformation(), seed + 1));
  }
  ss.setup();
  // The first exact solution, the check budget or the (wall-clock) cap, whichever comes first.
  const std::int64_t deadline = t0 + static_cast<std::int64_t>(options_.timeout_s * 1e9);
  bool capped = false;
  const ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
      ob::PlannerTerminationCondition([&] {
        if (checks >= options_.max_checks) return true;
        capped = capped || realtime::monotonic_ns() > deadline;
        return capped;
      }),
      ob::exactSolnPlannerTerminationCondition(ss.getProblemDefinition()));
  const ob::PlannerStatus st = ss.solve(ptc);
  out.checks = checks;
  if (st != ob::PlannerStatus::EXACT_SOLUTION) return fail(capped ? "timeout" : "budget");
  // Deterministic shortcut: from each kept state, the farthest later state reachable in a
  // straight valid motion.
  const og::PathGeometric& raw = ss.getSolutionPath();
  const auto si = ss.getSpaceInformation();
  og::PathGeometric path(si);
  {
    std::size_t i = 0;
    const std::size_t last = raw.getStateCount() - 1;
    path.append(raw.getState(0));
    while (i < last) {
      std::size_t j = last;
      while (j > i + 1 && !si->checkMotion(raw.getState(i), raw.getState(j))) --j;
      path.append(raw.getState(j));
      i = j;
    }
  }
  out.checks = checks;
  // Waypoints after the start, consecutive ones at most waypoint_step apart in every joint
  // (coarser if the path would need more than kMaxGuidanceWaypoints).
  const std::size_t m = path.getStateCount();
  auto at = [&](std::size_t i, int j) {
    return path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values[j];
  };
  double step = options_.waypoint_step;
  auto pieces = [&](std::size_t i) {
    double d = 0.0;
    for (int j = 0; j < n; ++j) d = std::max(d, std::abs(at(i, j) - at(i - 1, j)));
    return std::max(1, static_cast<int>(std::ceil(d / step)));
  };
  for (;;) {
    int total = 0;
    for (std::size_t i = 1; i < m; ++i) total += pieces(i);
    if (total <= kMaxGuidanceWaypoints) break;
    step *= 1.5;
  }
  int k = 0;
  for (std::size_t i = 1; i < m; ++i) {
    const int p = pieces(i);
    for (int s = 1; s <= p; ++s) {
      const double f = static_cast<double>(s) / p;
      auto& w = out.q[static_cast<std::size_t>(k++)];
      w.fill(0.0);
      for (int j = 0; j < n; ++j)
        w[static_cast<std::size_t>(j)] = (1 - f) * at(i - 1, j) + f * at(i, j);
    }
  }
  out.count = k;
  out.ok = k > 0;
  out.plan_ms = 1e-6 * static_cast<double>(realtime::monotonic_ns() - t0);
}

}  // namespace sai::rt::nmpc
