// ServoLoop: one arm's 1 kHz servo cycle (DESIGN.md §3). step(now) does, in order:
//   drain events (enable / disable / e-stop / reset / hold) -> HAL read -> validate (status,
//   stamp advancing, finite, within limits) -> F/T pipeline on a new sensor sample -> command
//   selection (fresh setpoint, else hold) -> limiter (position, velocity, acceleration, jerk)
//   -> staleness watchdog -> safety state machine -> never-non-finite guard -> stop request to
//   the HAL when it changes (hal::Arm::request_stop) -> HAL write -> flight recorder -> state
//   snapshot (triple buffer).
// step() never allocates, locks, logs or does I/O except through the HAL (tests prove it).
// Inputs: jog setpoints (one writer thread, e.g. comms or a script) and plans (one writer: the
// planner thread), each through a TripleBuffer. Events through an SpscQueue (one producer
// thread); snapshots through a TripleBuffer (one reader thread).
// Motion authority (docs/safety.md): an input drives the arm only while the command behind it is
// current. The loop keeps two floors, one for goals (plans carry their goal's stamp) and one for
// jog setpoints; an input stamped before its floor is void. E-stop, Fault, Hold (user-hold,
// e-stop, shutdown; not the input pauses stale-command / planner-failure), enable, reset and
// hold_all() raise both floors (nothing asked for before them moves the
// arm again); cancel_goals() raises the goal floor; the latest command kind wins: a jog newer
// than the goal cancels the goal, a plan for a goal newer than the jog voids the jog. The
// planner thread reads the goal floor from its snapshot and drops a cleared goal.
// E-stop is a sticky atomic (request_estop), read every cycle with no queue in between; the
// latch shows in the snapshot and is cleared only by a reset stamped after the request (and not
// while the arm is in Fault and still moving).
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>

#include "hal/arm.hpp"
#include "rt/ft/ft_pipeline.hpp"
#include "rt/plan/targets.hpp"
#include "rt/servo/flight_recorder.hpp"
#include "rt/servo/limiter.hpp"
#include "rt/servo/safety.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/realtime/spsc_queue.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

// Timestamped joint-velocity setpoint (latest value wins).
struct Setpoint {
  hal::JointArray velocity{};
  std::int64_t stamp_ns = 0;  // CLOCK_MONOTONIC time it was produced
  std::uint64_t seq = 0;
};

enum class EventType : std::uint8_t { kEnable, kDisable, kEstop, kReset, kHold };
struct ServoEvent {
  EventType type = EventType::kHold;
  std::int64_t stamp_ns = 0;
};

struct ServoCounters {
  std::uint64_t cycles = 0;
  std::uint64_t hal_read_errors = 0;
  std::uint64_t hal_stale_reads = 0;
  std::uint64_t hal_write_errors = 0;
  std::uint64_t non_finite_inputs = 0;
  std::uint64_t non_finite_commands = 0;
  std::uint64_t stale_transitions = 0;
  std::uint64_t plans_rejected = 0;
  std::uint64_t ft_samples = 0;
  std::uint64_t ft_rejected = 0;
  std::uint64_t events_dropped = 0;  // post_event on a full queue
  std::uint64_t plans_void = 0;      // plans for a goal that was already cleared
};

struct ServoSnapshot {
  std::uint64_t cycle = 0;
  std::int64_t stamp_ns = 0;
  int dof = 0;
  SafetyState state = SafetyState::kDisabled;
  Reason reason = Reason::kNone;
  bool estop_latched = false;
  std::uint32_t hal_fault_code = 0;
  hal::JointArray position{};
  hal::JointArray velocity{};  // measured
  hal::JointArray command{};   // written
  hal::JointArray command_accel{};
  std::uint64_t plan_seq = 0;      // last plan applied
  std::uint64_t setpoint_seq = 0;  // last setpoint applied
  std::int64_t setpoint_stamp_ns = 0;
  std::int64_t goal_floor_ns = 0;       // goals stamped before this are void (cleared)
  std::int64_t jog_floor_ns = 0;        // jog setpoints stamped before this are void
  std::int64_t plan_goal_stamp_ns = 0;  // goal served by the last plan accepted
  std::uint64_t plan_goal_seq = 0;
  bool ft_valid = false;
  Wrench6 wrench{};      // compensated + filtered external wrench
  Wrench6 wrench_raw{};  // last raw sensor sample
  std::uint64_t ft_sample_count = 0;
  // Held mass beyond the calibrated payload (rt/ft/weight_estimator.hpp): valid once the F/T
  // pipeline has processed a sample.
  bool weight_valid = false;
  double held_mass_g = 0.0;
  double tare_g = 0.0;
  double flow_gps = 0.0;
  ServoCounters counters{};
};

struct ServoOptions {
  double rate_hz = 1000.0;
  double staleness_ms = 100.0;
  double stop_decel_scale = 1.0;
  double limit_margin = 0.01;
  double lookahead_s = 0.03;
  int hal_error_limit = 5;     // consecutive failed reads/writes before Fault
  double hal_stale_ms = 20.0;  // stamp not advancing for this long -> Fault
  // A joint whose reading stays bit-identical while the commands written since its last change
  // add up to this much travel -> Fault(encoder-frozen): the stamps advance but the encoder (or
  // the drive's reporting) is stuck, and the arm would run on blind. 0 disables the check.
  double frozen_travel_rad = 0.01;
  std::size_t flight_recorder_len = 2000;
  static ServoOptions from_config(const robot::ServoConfig& c);
};

class ServoLoop {
 public:
  ServoLoop(const robot::ArmModel& arm, const ServoOptions& options, hal::Arm& hal,
            hal::FtSensor* ft = nullptr, std::optional<FtPipeline> ft_pipeline = std::nullopt);

  // --- producer side (non-RT threads) ---
  void submit_setpoint(const Setpoint& sp) noexcept { setpoints_.write(sp); }
  void submit_plan(const Plan& plan) noexcept { plans_.write(plan); }
  // Planner thread: set while its planning fails, so a plan running out becomes
  // Hold(planner-failure) rather than Hold(stale-command).
  void report_planner_failure(bool failing) noexcept {
    planner_failing_.store(failing, std::memory_order_release);
  }
  // `stamp_ns`: when the producer received the command (CLOCK_MONOTONIC; 0 = the servo cycle's
  // time). False (and counters.events_dropped + 1) when the queue is full.
  bool post_event(EventType type, std::int64_t stamp_ns = 0) noexcept;
  // Sticky e-stop, no queue: the servo loop latches it in its next cycle. `stamp_ns` orders it
  // against resets (a reset stamped earlier does not clear it). Any thread; lock-free.
  void request_estop(std::int64_t stamp_ns) noexcept;
  // Goals stamped before `stamp_ns` are void (CancelGoal). Any thread; lock-free.
  void cancel_goals(std::int64_t stamp_ns) noexcept;
  // Hold (reason user-hold) and clear goals and jogs stamped before `stamp_ns`, without the
  // event queue (link loss, a failing comms thread). Any thread; lock-free.
  void hold_all(std::int64_t stamp_ns) noexcept;
  // Tare the held-mass estimate (issue 16 §1) in the next cycle with an F/T estimate; a request
  // made before the first F/T sample waits for it. Any thread; lock-free.
  void request_tare(std::int64_t stamp_ns) noexcept;
  // Exit path (ServoThread): brake at the full acc_max from now on, and the HAL disabled.
  void force_stop() noexcept { force_stop_.store(true, std::memory_order_release); }
  void disable_hal() noexcept;
  // --- consumer side ---
  // Two single-reader snapshot channels: one for the comms / monitoring thread, one for the
  // planner thread.
  bool latest_snapshot(ServoSnapshot& out) noexcept { return snapshots_.read_latest(out); }
  bool planner_snapshot(ServoSnapshot& out) noexcept { return planner_snapshots_.read_latest(out); }
  FlightRecorder& flight_recorder() { return recorder_; }

  // --- servo thread ---
  void step(std::int64_t now_ns) noexcept;
  // True once Hold/Fault/Disabled and the commanded velocity is zero.
  bool stopped() const noexcept;
  void request_shutdown() noexcept { shutdown_.store(true, std::memory_order_release); }

  SafetyState state() const { return state_; }
  Reason reason() const { return reason_; }
  bool estop_latched() const { return estop_; }
  const ServoCounters& counters() const { return counters_; }
  const ServoSnapshot& last_snapshot() const { return snap_; }  // servo thread / after join
  const robot::ArmModel& arm() const { return arm_; }
  int dof() const { return dof_; }
  bool has_ft() const { return ft_ != nullptr; }
  const robot::FtSensorModel& ft_mount() const { return ft_pipeline_->mount(); }  // has_ft()

 private:
  void enter(SafetyState s, Reason r) noexcept;
  void fault(Reason r) noexcept { enter(SafetyState::kFault, r); }
  void handle_event(const ServoEvent& e, std::int64_t now_ns) noexcept;
  bool read_and_validate(std::int64_t now_ns) noexcept;
  // Voids every goal and jog stamped before `stamp_ns` (floors only rise).
  void clear_commands(std::int64_t stamp_ns) noexcept;

  const robot::ArmModel& arm_;
  ServoOptions options_;
  hal::Arm& hal_;
  hal::FtSensor* ft_;
  std::optional<FtPipeline> ft_pipeline_;
  int dof_;
  std::int64_t staleness_ns_;
  std::int64_t hal_stale_ns_;
  JointLimiter limiter_;
  FlightRecorder recorder_;

  realtime::TripleBuffer<Setpoint> setpoints_;
  realtime::TripleBuffer<Plan> plans_;
  std::atomic<bool> planner_failing_{false};
  realtime::SpscQueue<ServoEvent, 64> events_;
  std::atomic<std::uint64_t> events_dropped_{0};
  std::atomic<std::int64_t> estop_request_ns_{0};
  std::atomic<std::int64_t> cancel_request_ns_{0};
  std::atomic<std::int64_t> hold_request_ns_{0};
  std::atomic<std::int64_t> tare_request_ns_{0};
  std::int64_t tare_seen_ns_ = 0;
  std::atomic<bool> force_stop_{false};
  realtime::TripleBuffer<ServoSnapshot> snapshots_;
  realtime::TripleBuffer<ServoSnapshot> planner_snapshots_;
  std::atomic<bool> shutdown_{false};

  SafetyState state_ = SafetyState::kDisabled;
  Reason reason_ = Reason::kNone;
  bool estop_ = false;
  bool disable_pending_ = false;
  std::int64_t now_ns_ = 0;         // this cycle's time
  std::int64_t goal_floor_ns_ = 0;  // motion authority floors (see the header comment)
  std::int64_t jog_floor_ns_ = 0;
  std::int64_t estop_cleared_ns_ = 0;  // e-stop requests stamped at or before this are reset
  std::int64_t hold_seen_ns_ = 0;
  bool hal_disabled_ = false;
  bool hal_disabled_after_fault_ = false;
  hal::StopRequest stop_sent_ = hal::StopRequest::kNone;
  Setpoint setpoint_{};
  Plan plan_{};
  hal::ArmState hal_state_{};
  hal::JointArray q_{};   // last valid measured position
  hal::JointArray dq_{};  // last valid measured velocity
  bool have_state_ = false;
  std::int64_t last_stamp_ns_ = 0;
  std::int64_t last_stamp_change_ns_ = 0;
  std::int64_t last_valid_ns_ = 0;
  int read_errors_in_row_ = 0;
  int write_errors_in_row_ = 0;
  hal::JointArray frozen_travel_{};  // commanded travel since each joint's reading last changed
  hal::WrenchSample wrench_{};
  std::int64_t last_wrench_stamp_ = 0;
  kinematics::ChainState fk_{};
  hal::JointVelocityCommand command_{};
  ServoCounters counters_{};
  ServoSnapshot snap_{};
};

}  // namespace sai::rt
