// NmpcPlanner: NMPC-MP (dissertation ch. 4, DESIGN.md §4) for one arm, behind rt::Planner.
//
// Each plan() solves eq. 4.44 by batch single shooting over U = [u_0 .. u_{ch-1}]
// (q_{i+1} = q_i + u_i t_s, u_{ch-1} held to ph) with NLopt SLSQP:
//   cost eq. 4.51 (pose error eq. 4.47: T_d - T_i and Pi_d xi_i, eq. 4.45), analytic gradient
//   eq. 4.56 through ee_jacobian / quaternion_jacobian;
//   collision constraints TH + inner_margin - sd <= 0 (FCL signed distance, gradient eq. 4.60
//   through position_jacobian at the witness point), for the (step, capsule, obstacle) pairs
//   whose signed distance on the initial guess is below TH + inner_margin + screen_margin,
//   aggregated per (step, capsule) (or per step / per pair: NmpcParams::aggregation);
//   velocity bounds as box bounds; with acc_bounds |u_0 - v_cmd| <= a t_s (box bounds) and
//   |u_k - u_{k-1}| <= a t_s (linear, screened); for limited joints q_min + m <= q_i <= q_max - m
//   at every step (linear, screened to a band near the limit).
// SLSQP runs on diagonally scaled inputs (y = d * U, d^2 ~ the cost Hessian's diagonal; see
// docs/nmpc.md "Solver scaling"), so it converges within the evaluation cap.
// Warm start by shifting the last solution by the elapsed time (§4.2.5); restoration (eq. 4.70,
// constant cost) when the guess violates a constraint; evaluations spread over `threads`
// pre-started workers (the horizon steps are split between them). The evaluation and time budget
// bound every step.
// Every plan is then checked independently (all pairs, no screening, check_substeps samples per
// model step over the whole horizon, joint limits): a plan with sd < TH - check_tol anywhere is
// never returned (kFailed; the servo goes on with the previous plan until it is stale, then
// Hold(planner-failure)). A goal inside a static obstacle (within TH) fails with
// FailureReason::kGoalInCollision.
//
// Obstacles: the ObstacleSet (primitives, predicted over the horizon from their velocities),
// the robot's static boxes (Movo torso), extra static geometry (meshes, OctoMaps) and, when
// connected, the capsules of a peer arm at poses predicted from the peer planner's last plan.
// Allocation: our code allocates only in the constructor and add_static_geometry(); NLopt's
// SLSQP allocates its own work arrays inside nlopt_optimize (not on the servo thread).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/nmpc/worker_pool.hpp"
#include "rt/plan/planner.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

struct nlopt_opt_s;

namespace sai::rt::nmpc {

enum class FailureReason : std::uint8_t {
  kNone = 0,
  kBadInput,          // missing or non-finite state / goal
  kGoalInCollision,   // goal position within TH of a static obstacle
  kInfeasible,        // no feasible iterate (restoration failed too)
  kCheckFailed,       // the independent check rejected the solution (and the fallback)
  kUnknownObstacle,   // an obstacle of unknown shape: no plan can be checked against it
};
const char* to_string(FailureReason r);

struct NmpcStepStats {
  int evaluations = 0;          // SLSQP evaluations (cost + gradient) of the main solve
  int restore_evaluations = 0;  // of the restoration solve
  int constraints = 0;          // collision + linear constraints handed to SLSQP
  int collision_constraints = 0;
  bool warm = false;            // started from the shifted previous solution
  bool restored = false;        // restoration ran
  bool rescreened = false;      // second solve after the check found unscreened pairs
  bool guess_feasible = false;
  double cost = 0.0;
  double min_sd = 0.0;          // minimum signed distance over the checked horizon
  double solve_ms = 0.0;
  FailureReason failure = FailureReason::kNone;
  int nlopt_result = 0;
};

// A planned joint trajectory, published after every accepted plan for a peer arm's planner:
// q[k] at stamp + k * dt, k = 0..steps.
struct ArmPrediction {
  int steps = 0;
  double dt = 0.0;
  std::int64_t stamp_ns = 0;
  std::array<hal::JointArray, kMaxPlanSteps + 1> q{};
};

class NmpcPlanner : public Planner {
 public:
  // Plans for robot.arms[arm]. `robot` must outlive the planner.
  NmpcPlanner(const robot::RobotModel& robot, int arm, NmpcParams params);
  ~NmpcPlanner() override;
  NmpcPlanner(const NmpcPlanner&) = delete;
  NmpcPlanner& operator=(const NmpcPlanner&) = delete;

  // Parameters: Table 4.2 defaults <- robot YAML `nmpc:` (robot.source) <- scene `nmpc:`.
  static Result<NmpcParams> params_for(const robot::RobotModel& robot,
                                       const std::filesystem::path* scene = nullptr);
  static Result<std::unique_ptr<NmpcPlanner>> create(const robot::RobotModel& robot, int arm,
                                                     const std::filesystem::path* scene = nullptr);

  PlanStatus plan(const PlannerInput& in, Plan& out) noexcept override;
  const char* name() const noexcept override { return "nmpc"; }

  // Before planning starts (allocates).
  void add_static_geometry(const StaticGeometry& g);
  // The other arm's planner: its capsules at the poses its last plan predicts become dynamic
  // obstacles of this one (Fig. 4.6). One reader per peer.
  void connect_peer(NmpcPlanner& peer);
  // Forget the warm start (next plan starts cold).
  void reset() noexcept { have_prev_ = false; }

  const NmpcParams& params() const { return params_; }
  const NmpcStepStats& last_stats() const { return stats_; }
  FailureReason last_failure() const { return stats_.failure; }
  int dof() const { return n_; }
  int variables() const { return nu_; }

  // ---- test / benchmark hooks (planner thread only) ----
  // Sets up one problem (what plan() does before solving): state q0 with commanded velocity v0,
  // goal, obstacles seen at now_ns. `guess` (size variables()) replaces the initial guess.
  void prepare(std::span<const double> q0, std::span<const double> v0, const GoalPose& goal,
               const ObstacleSet& obstacles, std::int64_t now_ns,
               std::span<const double> guess = {}) noexcept;
  // Cost (eq. 4.51) and gradient (eq. 4.56) at U; grad may be null.
  double cost(const double* u, double* grad) noexcept;
  // Constraint values (size num_constraints()) and gradients (row-major, m x variables()).
  void constraints(const double* u, double* g, double* grad) noexcept;
  int num_constraints() const { return m_; }
  const std::vector<double>& guess() const { return guess_; }
  // Runs restoration on the prepared guess; returns true if the result is feasible.
  bool restore() noexcept;
  // Independent check of U (whole horizon, all pairs); min signed distance into min_sd.
  bool check(const double* u, double& min_sd) noexcept;
  // One SLSQP solve from the prepared guess, result in `u` (size variables()).
  bool solve(double* u) noexcept;
  // Filled by every evaluation at U: the max constraint value (<= 0: feasible).
  double max_violation(const double* u) noexcept;

 private:
  struct Pair {
    int capsule = 0;
    int obstacle = 0;
  };
  struct Group {
    int step = 0;
    int first = 0;  // into pairs_
    int count = 0;
  };
  struct LinCon {
    int kind = 0;  // 0: position limit at step, 1: delta-u
    int step = 0;  // step i (kind 0) or input k (kind 1)
    int joint = 0;
    double sign = 1.0;
    double bound = 0.0;
  };
  struct WorkerScratch {
    kinematics::ChainState fk;
    kinematics::Jacobian6 j6;
    kinematics::JacobianQuat jq;
    kinematics::Jacobian3 j3;
  };
  struct ObstacleSlot {
    const fcl::CollisionGeometryd* geom = nullptr;
    bool is_static = false;
  };

  static void eval_body(void* ctx, int worker, int begin, int end);
  void eval_steps(int worker, int begin, int end) noexcept;
  void evaluate(const double* u) noexcept;  // fills the cache for u
  void rollout(const double* u, std::vector<hal::JointArray>& q) const noexcept;
  double coef(int i, int k) const noexcept;
  void build_obstacles(const ObstacleSet& obstacles, std::int64_t now_ns) noexcept;
  void screen(const double* extra = nullptr) noexcept;
  double pair_distance(WorkerScratch& w, int capsule, int obstacle, int sample,
                       Eigen::Vector3d& pr, Eigen::Vector3d& po) noexcept;
  int run_nlopt(nlopt_opt_s* opt, bool restoration, double* x, int max_eval,
                double budget_ms) noexcept;
  void record_if_feasible(const double* x, double f) noexcept;
  static double nlopt_cost(unsigned n, const double* x, double* grad, void* data);
  static double nlopt_zero(unsigned n, const double* x, double* grad, void* data);
  static void nlopt_cons(unsigned m, double* result, unsigned n, const double* x, double* grad,
                         void* data);

  const robot::RobotModel& robot_;
  const robot::ArmModel& arm_;
  NmpcParams params_;
  int n_;   // dof
  int nu_;  // n * ch
  int samples_;  // check samples over the horizon: ph * check_substeps + 1

  std::vector<CapsuleGeom> capsules_;
  // Obstacles: [0, kMaxObstacles) set slots, then static boxes, extras, peer capsules.
  std::vector<ShapeSlot> shape_slots_;
  std::vector<std::shared_ptr<fcl::Boxd>> boxes_;
  std::vector<StaticGeometry> extras_;
  std::vector<CapsuleGeom> peer_capsules_;
  const robot::ArmModel* peer_arm_ = nullptr;
  realtime::TripleBuffer<ArmPrediction>* peer_prediction_ = nullptr;
  ArmPrediction peer_pred_{};
  bool have_peer_pred_ = false;
  realtime::TripleBuffer<ArmPrediction> prediction_;
  std::vector<ObstacleSlot> obstacles_;
  int num_obstacles_ = 0;
  std::vector<Eigen::Isometry3d> poses_;  // [obstacle * samples_ + sample]
  kinematics::ChainState peer_fk_;

  // Problem data.
  hal::JointArray q0_{};
  hal::JointArray v0_{};
  Eigen::Vector3d p_goal_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond xi_goal_ = Eigen::Quaterniond::Identity();
  Eigen::Matrix<double, 3, 4> pi_d_ = Eigen::Matrix<double, 3, 4>::Zero();
  double th_eff_ = 0.0;
  std::vector<double> lb_, ub_, guess_, tol_;
  std::vector<Pair> pairs_;
  std::vector<Group> groups_;
  std::vector<int> step_group_begin_;  // [ph + 2]
  std::vector<LinCon> lin_;
  int m_ = 0;
  bool goal_in_collision_ = false;

  // Evaluation cache.
  std::vector<double> cache_u_;
  bool cache_valid_ = false;
  std::vector<hal::JointArray> q_traj_;  // q_0..q_ph
  std::vector<double> step_cost_;        // [ph + 1]
  std::vector<double> step_grad_;        // [(ph + 1) * n]
  std::vector<double> group_value_;      // [groups]
  std::vector<double> group_grad_;       // [groups * n] (w.r.t. q_step)
  double cache_cost_ = 0.0;
  std::vector<double> cache_grad_;       // [nu]
  std::vector<WorkerScratch> scratch_;
  WorkerPool pool_;
  bool eval_constraints_ = true;
  // For check(): all pairs at all samples.
  std::vector<hal::JointArray> check_q_;
  std::vector<double> check_min_;  // per sample
  std::vector<hal::JointArray> extra_q_;
  std::vector<kinematics::ChainState> extra_fk_;
  std::vector<double> rejected_;

  // Solver state.
  nlopt_opt_s* opt_ = nullptr;
  nlopt_opt_s* restore_opt_ = nullptr;
  std::vector<double> x_, best_x_, prev_u_, tmp_;
  double best_cost_ = 0.0;
  bool have_best_ = false;
  int evals_ = 0;
  std::int64_t deadline_ns_ = 0;
  std::int64_t step_deadline_ns_ = 0;  // plan(): time_budget_ms covers all solves of one step
  bool restoring_ = false;
  bool have_prev_ = false;
  std::int64_t prev_stamp_ns_ = 0;
  NmpcStepStats stats_{};
  std::vector<double> cons_tmp_;
  // SLSQP works on y = scale_ * u (diagonal preconditioning, see run_nlopt); unscaled_ holds u.
  std::vector<double> scale_, unscaled_, slb_, sub_;
  void unscale(const double* y) noexcept;
};

}  // namespace sai::rt::nmpc
