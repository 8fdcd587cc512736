// NmpcPlanner: NMPC-MP (dissertation ch. 4, DESIGN.md §4) for one arm, behind rt::Planner.
//
// Each plan() solves eq. 4.44 by batch single shooting over U = [u_0 .. u_{ch-1}]
// (q_{i+1} = q_i + u_i t_s, u_{ch-1} held to ph). The parts, one unit each:
//   HorizonObstacles  (horizon_obstacles.hpp): every obstacle's pose over the horizon, incl. the
//                     peer arm's capsules predicted from its last plan;
//   ConstraintScreen  (constraint_screen.hpp): which collision / limit / delta-u constraints
//                     SLSQP gets, chosen on the initial guess;
//   HorizonProblem    (horizon_problem.hpp): bounds, guess, cost + gradient, constraints +
//                     Jacobians;
//   SlsqpSolver       (slsqp_solver.hpp): NLopt SLSQP with its scaling, restoration, budgets;
//   PlanCheck         (plan_check.hpp): the independent check every returned plan passes.
// This class sets a step up (goal, goal-in-collision test, velocity / acceleration bounds, warm
// start by shifting the last solution by the elapsed time, §4.2.5), runs solve -> check (with one
// re-screen and re-solve when the solution ran into pairs the screen had left out, then the
// restored guess as a fallback) and publishes the accepted plan for a peer arm. A plan that fails
// the check is never returned (kFailed; the servo goes on with the previous plan until it is
// stale, then Hold(planner-failure)). A goal inside a static obstacle (within TH) fails with
// FailureReason::kGoalInCollision.
// Allocation: our code only in the constructor, add_static_geometry() and connect_peer(); FCL's
// signed-distance queries and NLopt's SLSQP (nlopt_optimize) allocate inside every step
// (planner thread, not the servo thread; counted in tests/unit/test_nmpc.cpp, NmpcAlloc).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/constraint_screen.hpp"
#include "rt/nmpc/goal_check.hpp"
#include "rt/nmpc/guidance.hpp"
#include "rt/nmpc/horizon_obstacles.hpp"
#include "rt/nmpc/horizon_problem.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/nmpc/nmpc_stats.hpp"
#include "rt/nmpc/plan_check.hpp"
#include "rt/nmpc/self_collision.hpp"
#include "rt/nmpc/slsqp_solver.hpp"
#include "rt/plan/planner.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

class NmpcPlannerTestAccess;  // tests/support/nmpc_access.hpp (tests and benchmarks only)

class NmpcPlanner : public Planner {
 public:
  // Plans for robot.arms[arm]. `robot` must outlive the planner.
  NmpcPlanner(const robot::RobotModel& robot, int arm, NmpcParams params);
  ~NmpcPlanner() override;
  NmpcPlanner(const NmpcPlanner&) = delete;
  NmpcPlanner& operator=(const NmpcPlanner&) = delete;

  // Parameters (Table 4.2 <- robot YAML <- scene), nmpc_params.hpp.
  static Result<NmpcParams> params_for(const robot::RobotModel& robot,
                                       const std::filesystem::path* scene = nullptr) {
    return nmpc::params_for(robot, scene);
  }
  static Result<std::unique_ptr<NmpcPlanner>> create(const robot::RobotModel& robot, int arm,
                                                     const std::filesystem::path* scene = nullptr);

  PlanStatus plan(const PlannerInput& in, Plan& out) noexcept override;
  const char* name() const noexcept override { return "nmpc"; }
  // "time-cap" when the time cap (CPU time) cut the failed step short, else
  // to_string(last_failure()).
  const char* failure_reason() const noexcept override {
    return stats_.time_capped ? "time-cap" : to_string(stats_.failure);
  }
  // The accepted plan's rollout decimated to kMaxHorizonPoints with each point's EE position,
  // stage cost e^T Q e (Q_pos, Q_quat at every step, as Fig. 4.9 defines it) and clearance (the
  // exact minimum signed distance over every capsule-obstacle pair at that step, FCL, which
  // allocates inside as in every step). Our code does not allocate.
  bool horizon(PlannedHorizon& out) noexcept override;

  // Before planning starts (allocates).
  void add_static_geometry(const StaticGeometry& g);
  // The other arm's planner: its capsules at the poses its last plan predicts become dynamic
  // obstacles of this one (Fig. 4.6). One reader per peer.
  void connect_peer(NmpcPlanner& peer);
  // Global guidance (issue 20 §4), before planning starts; not owned, must outlive the planner's
  // use. With it, a progress monitor watches every step (goal not approached over
  // stall_window_s) and on a stall asks it for a joint path (request(): wait-free); the steps go
  // on planning locally meanwhile and, once the path has arrived (poll(): wait-free), plan toward
  // its waypoints' end-effector poses (plus a joint-space pull) one after the other, then the
  // goal. The planner thread never waits for the global planner (except with the benchmark-only
  // GuidanceOptions::lockstep).
  void set_guidance(GlobalGuidance* g) noexcept { guidance_ = g; }
  // Forget the warm start (next plan starts cold).
  void reset() noexcept { have_prev_ = false; }

  const NmpcParams& params() const { return params_; }
  const NmpcStepStats& last_stats() const { return stats_; }
  FailureReason last_failure() const { return stats_.failure; }
  int dof() const { return n_; }
  int variables() const { return nu_; }

 private:
  friend class NmpcPlannerTestAccess;

  // Sets up one problem (what plan() does before solving): state q0 with commanded velocity v0,
  // goal, obstacles seen at now_ns. `guess` (size variables()) replaces the initial guess.
  void prepare(std::span<const double> q0, std::span<const double> v0, const GoalPose& goal,
               const ObstacleSet& obstacles, std::int64_t now_ns,
               std::span<const double> guess = {}) noexcept;
  bool goal_in_collision(const GoalPose& goal) const noexcept;
  void set_bounds(const hal::JointArray& v0) noexcept;
  void set_guess(std::span<const double> guess, std::int64_t now_ns) noexcept;
  void screen(const double* extra = nullptr) noexcept;
  bool reached(std::span<const double> q0) noexcept;
  void publish_prediction(std::int64_t now_ns) noexcept;
  void publish_still(std::int64_t now_ns) noexcept;
  // The goal this step plans toward: the goal, or the current waypoint of a global path.
  const GoalPose& guide(const GoalPose& goal, const PlannerInput& in,
                        std::span<const double> q0) noexcept;

  const robot::RobotModel& robot_;
  const robot::ArmModel& arm_;
  NmpcParams params_;
  int n_;   // dof
  int nu_;  // n * ch

  std::vector<CapsuleGeom> capsules_;
  std::vector<SelfPair> self_pairs_;  // the arm's self-collision pairs (robot YAML)
  HorizonObstacles obstacles_;
  ConstraintScreen screen_;
  HorizonProblem problem_;
  SlsqpSolver solver_;
  PlanCheck check_;
  ExecState exec_;  // the servo's state of this step (the check's executed trajectory)
  GoalCheck goal_check_;
  realtime::TripleBuffer<ArmPrediction> prediction_;  // read by a peer arm's planner

  bool goal_in_collision_ = false;
  std::vector<double> x_, prev_u_, zeros_, rejected_;
  std::vector<hal::JointArray> q_traj_;  // [ph + 1], the accepted plan's rollout
  bool have_rollout_ = false;            // q_traj_ is this step's accepted plan
  kinematics::ChainState horizon_fk_;
  bool have_prev_ = false;
  std::int64_t prev_stamp_ns_ = 0;
  NmpcStepStats stats_{};
  // Guidance state (all preallocated).
  GlobalGuidance* guidance_ = nullptr;
  std::int64_t goal_stamp_ = -1;
  std::array<double, 3> goal_pos_{};
  std::array<double, 4> goal_ori_{};
  double best_progress_ = 0.0;
  std::int64_t best_ns_ = 0;
  std::uint64_t pending_ = 0;  // id of the request in flight (0: none)
  bool guided_ = false;
  int wp_ = 0;
  int wp_count_ = 0;
  std::array<hal::JointArray, kMaxGuidanceWaypoints> wp_q_{};
  std::array<GoalPose, kMaxGuidanceWaypoints> wp_pose_{};
  std::array<hal::JointArray, 2> req_q_{};
  kinematics::ChainState guide_fk_;
};

}  // namespace sai::rt::nmpc
