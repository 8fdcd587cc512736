// PourTask: one pour of sai-host (issue 16 §3), as a state machine over the arm state sai-rt
// publishes and the goals sai-host sends it. No sockets, no protobuf (PourService adapts it):
// tested frame by frame.
//
// Geometry (the twin's grasp, sim/backend/liquid_twin.hpp, and PourEnv's, sim/pour/pour_env.hpp):
// the cup is held upright when the task starts, its axis `grasp_offset` ahead of the tool point
// (ahead = the horizontal direction from the arm's base to the tool point: the cup's spout side);
// the pivot is the point of the cup's axis at the tool point's height. The pour frame has x =
// ahead, z = up and its origin at the receiver's base centre. Tilting the cup by theta about the
// pour frame's y axis through the pivot gives the end-effector goal.
//
// Phases: approach (one NMPC-MP goal: the cup upright with its pivot at the pour position of
// Algorithm 4 above the receiver; the receiver is sent as an obstacle first) -> weigh (held still
// for weigh_s: the held mass at the start) -> pour (every control period: the 12-D observation,
// the controller's action, the action handler of Algorithm 4, one pose goal) -> tilt_back (the
// handler's tilt back after the stop rule) -> settle (upright, settle_s: the last liquid lands) ->
// retreat (goal: the pose the task started from) -> done. Final phases: done, cancelled,
// aborted. The measured weight is the held mass at the start minus the held mass now.
// Safety: an e-stop, a Fault, a stopping Hold (user-hold, shutdown, estop), a planner failure
// lasting 3 s, no state for state_timeout_s or a phase timeout abort the task; it then asks for a
// CancelGoal (nothing pending; an e-stop leaves the cup where it stopped). cancel() tilts the cup
// back upright where it is, then cancels the goal: the arm holds. Lease loss: abort().
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "host/pour/action_handler.hpp"
#include "host/pour/controllers.hpp"
#include "host/pour/pour_config.hpp"
#include "host/pour/reach.hpp"

namespace sai::host::pour {

enum class ArmSafety { kDisabled, kReady, kEnabled, kHold, kFault };

// What the task reads of one ArmState.
struct ArmSnapshot {
  std::int64_t received_ns = 0;  // host clock when it arrived
  std::uint64_t cycle = 0;       // servo cycle (new state = new cycle)
  Eigen::Isometry3d ee = Eigen::Isometry3d::Identity();
  Eigen::Vector3d base = Eigen::Vector3d::Zero();  // the arm's base (first link) position
  std::vector<double> joints;  // joint positions (rad); empty: unknown (no reach limit)
  double held_mass_g = 0.0;
  std::int64_t stamp_ns = 0;  // servo clock of the state (0: use received_ns)
  bool weight_valid = false;
  ArmSafety safety = ArmSafety::kDisabled;
  std::string reason;  // safety reason code, e.g. "user-hold"
  bool estop = false;
  std::string plan_failure;
  std::optional<double> twin_poured_g, twin_spilled_g;
};

enum class PourPhase {
  kApproach,
  kWeigh,
  kPour,
  kTiltBack,
  kSettle,
  kRetreat,
  kDone,
  kCancelled,
  kAborted
};
const char* to_string(PourPhase p);

struct PourSpec {
  std::string arm;
  LiquidFeatures liquid;
  ContainerGeometry container;                       // held
  ContainerGeometry receiver;                        // its geometry (obstacle, handler)
  std::optional<Eigen::Vector3d> receiver_position;  // unset: settings' default placement
  double target_g = 100.0;
  std::string controller;  // its name
  std::string policy_id;
  // The arm's model, for the reach limit (settings' reach_min_singular_value); null: none. Must
  // outlive the task.
  const robot::ArmModel* arm_model = nullptr;
};

// What the task wants sent to sai-rt after a tick (in this order: obstacle, goal, cancel).
struct TaskOutput {
  struct Obstacle {  // the receiver: a vertical cylinder
    Eigen::Vector3d centre;
    double radius = 0.0, length = 0.0;
  };
  std::optional<Obstacle> obstacle;
  std::optional<Eigen::Isometry3d> goal;
  bool cancel_goal = false;
};

struct PourProgress {
  PourPhase phase = PourPhase::kApproach;
  bool active = true;
  double measured_g = 0.0, target_g = 0.0, error_g = 0.0, tilt_rad = 0.0;
  double elapsed_s = 0.0, pour_s = 0.0;
  std::string reason;
  std::optional<double> spilled_g, poured_truth_g;  // twin ground truth since the pour began
};

class PourTask {
 public:
  PourTask(PourSpec spec, std::unique_ptr<PourController> controller, PourSettings settings,
           std::int64_t now_ns, double average_error_g = 0.0);

  void on_state(const ArmSnapshot& s);
  TaskOutput tick(std::int64_t now_ns);
  void cancel(std::int64_t now_ns);
  // Ends the task where it is (lease lost, sai-host stopping): CancelGoal, no motion.
  void abort(const std::string& reason, std::int64_t now_ns);

  PourPhase phase() const { return phase_; }
  bool active() const { return !final(phase_); }
  // The pour itself runs without an operator (issue 16 §3 "a dropout during a pour continues").
  bool autonomous() const {
    return phase_ == PourPhase::kPour || phase_ == PourPhase::kTiltBack ||
           phase_ == PourPhase::kSettle;
  }
  PourProgress progress(std::int64_t now_ns) const;
  const PourSpec& spec() const { return spec_; }
  static bool final(PourPhase p) {
    return p == PourPhase::kDone || p == PourPhase::kCancelled || p == PourPhase::kAborted;
  }

  // Outflow (g/s) the predictive stop uses: the least-squares slope of held_mass_g over the last
  // flow_window_s of states in the pour (0 when fewer than 3 states); not the state's own flow_gps,
  // whose 0.5 Hz filter lags the stream by ~0.7 s.
  double outflow_gps() const;
  // The measured tilt's rate (rad/s) between the states of the last two control steps.
  double tilt_rate() const { return tilt_rate_; }

  // Geometry helpers (valid once the first state arrived; tests).
  double measured_tilt() const;
  Eigen::Vector3d measured_pivot() const;  // pour frame
  Eigen::Isometry3d ee_goal(const Eigen::Vector3d& pivot_in_frame, double tilt) const;
  // The pivot a pour goal uses at `tilt` for the handler's pivot (settings' lip_over_receiver).
  Eigen::Vector3d goal_pivot(const Eigen::Vector3d& pivot_in_frame, double tilt) const;
  const Eigen::Isometry3d& pour_frame() const { return frame_; }
  // Where onset_tilt_rate_radps starts to apply (rad; valid once weighed, huge when off).
  double slow_from_rad() const { return slow_from_rad_; }
  // The largest tilt this pour commands (max_tilt_rad, lowered by the reach limit at the pour's
  // start) and the reach limit itself (unset before the pour or without a model / joints).
  double max_tilt_rad() const { return limits_.max_tilt_rad; }
  const std::optional<ReachLimit>& reach() const { return reach_; }

 private:
  void setup(std::int64_t now_ns, TaskOutput& out);
  void enter(PourPhase p, std::int64_t now_ns, const std::string& reason = {});
  void fail(const std::string& reason, std::int64_t now_ns, TaskOutput& out);
  double measured_g() const { return held0_ - state_->held_mass_g; }
  void control_step(std::int64_t now_ns, TaskOutput& out);
  void limit_reach();  // lowers limits_.max_tilt_rad to the reach limit (settings, model, joints)

  PourSpec spec_;
  std::unique_ptr<PourController> controller_;
  PourSettings settings_;
  double average_error_g_ = 0.0;
  std::optional<ArmSnapshot> state_;
  bool set_up_ = false;
  PourPhase phase_ = PourPhase::kApproach;
  std::string reason_;
  std::int64_t start_ns_ = 0, phase_ns_ = 0, next_step_ns_ = 0, hold_since_ns_ = 0;
  std::int64_t pour_start_ns_ = 0, pour_end_ns_ = 0, end_ns_ = 0;
  // Geometry.
  Eigen::Isometry3d frame_ = Eigen::Isometry3d::Identity();  // pour frame in the world
  Eigen::Isometry3d ee0_ = Eigen::Isometry3d::Identity();    // start pose
  Eigen::Vector3d pivot_in_ee_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_in_ee_ = Eigen::Vector3d::UnitZ();
  HandlerGeometry geometry_;
  HandlerLimits limits_;
  HandlerState cmd_;  // commanded pivot (pour frame) and tilt
  double max_tilt_seen_ = 0.0;
  // Weighing.
  double weigh_sum_ = 0.0;
  int weigh_n_ = 0;
  std::uint64_t last_cycle_ = 0;
  double held0_ = 0.0;
  double slow_from_rad_ = 1e9;  // onset_tilt_rate_radps applies past this commanded tilt
  std::optional<ReachLimit> reach_;
  double twin_poured0_ = 0.0, twin_spilled0_ = 0.0;
  std::deque<std::pair<double, double>> held_window_;  // (servo time s, held_mass_g) in the pour
  double last_tilt_ = 0.0, last_tilt_t_ = -1.0, tilt_rate_ = 0.0;  // measured, per new state
  double final_g_ = 0.0;
  bool have_final_ = false;
  std::int64_t last_goal_ns_ = 0;
  bool cancel_requested_ = false;
};

}  // namespace sai::host::pour
