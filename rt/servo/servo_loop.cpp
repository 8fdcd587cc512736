#include "rt/servo/servo_loop.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt {

ServoOptions ServoOptions::from_config(const robot::ServoConfig& c) {
  ServoOptions o;
  o.rate_hz = c.rate_hz;
  o.staleness_ms = c.staleness_ms;
  o.stop_decel_scale = c.stop_decel_scale;
  o.flight_recorder_len = static_cast<std::size_t>(std::max(1, c.flight_recorder_len));
  return o;
}

ServoLoop::ServoLoop(const robot::ArmModel& arm, const ServoOptions& options, hal::Arm& hal,
                     hal::FtSensor* ft, std::optional<FtPipeline> ft_pipeline)
    : arm_(arm),
      options_(options),
      hal_(hal),
      ft_(ft),
      ft_pipeline_(std::move(ft_pipeline)),
      dof_(arm.chain.dof()),
      staleness_ns_(static_cast<std::int64_t>(options.staleness_ms * 1e6)),
      hal_stale_ns_(static_cast<std::int64_t>(options.hal_stale_ms * 1e6)),
      limiter_(arm.limits,
               LimiterConfig{1.0 / options.rate_hz, options.limit_margin, options.lookahead_s}),
      recorder_(options.flight_recorder_len) {
  command_.dof = dof_;
  snap_.dof = dof_;
  hal_state_.dof = dof_;
  if (!ft_pipeline_) ft_ = nullptr;
}

namespace {

void store_max(std::atomic<std::int64_t>& a, std::int64_t v) noexcept {
  std::int64_t cur = a.load(std::memory_order_relaxed);
  while (cur < v &&
         !a.compare_exchange_weak(cur, v, std::memory_order_release, std::memory_order_relaxed)) {
  }
}

}  // namespace

bool ServoLoop::post_event(EventType type, std::int64_t stamp_ns) noexcept {
  if (events_.try_push(ServoEvent{type, stamp_ns})) return true;
  events_dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void ServoLoop::request_estop(std::int64_t stamp_ns) noexcept {
  store_max(estop_request_ns_, std::max<std::int64_t>(stamp_ns, 1));
}

void ServoLoop::request_tare(std::int64_t stamp_ns) noexcept {
  store_max(tare_request_ns_, std::max<std::int64_t>(stamp_ns, 1));
}

void ServoLoop::cancel_goals(std::int64_t stamp_ns) noexcept {
  store_max(cancel_request_ns_, std::max<std::int64_t>(stamp_ns, 1));
}

void ServoLoop::hold_all(std::int64_t stamp_ns) noexcept {
  store_max(hold_request_ns_, std::max<std::int64_t>(stamp_ns, 1));
}

void ServoLoop::disable_hal() noexcept {
  if (!hal_disabled_) {
    hal_.disable();
    hal_disabled_ = true;
  }
}

void ServoLoop::clear_commands(std::int64_t stamp_ns) noexcept {
  goal_floor_ns_ = std::max(goal_floor_ns_, stamp_ns);
  jog_floor_ns_ = std::max(jog_floor_ns_, stamp_ns);
}

bool ServoLoop::stopped() const noexcept {
  return state_ != SafetyState::kEnabled && limiter_.stopped();
}

void ServoLoop::enter(SafetyState s, Reason r) noexcept {
  if (state_ == SafetyState::kFault && s != SafetyState::kReady && s != SafetyState::kDisabled) {
    return;  // a fault keeps its first (root-cause) reason until reset
  }
  if (state_ == s && reason_ == r) return;
  // Fault and every stopping Hold end the authority of every command given so far. The two
  // pauses of the input stream (stale-command, planner-failure) keep the goal: the arm resumes
  // only on a fresh, checked plan for the goal still asked for (a reset clears it anyway).
  const bool pause = r == Reason::kStaleCommand || r == Reason::kPlannerFailure;
  if (s == SafetyState::kFault || (s == SafetyState::kHold && !pause)) clear_commands(now_ns_);
  state_ = s;
  reason_ = r;
}

void ServoLoop::handle_event(const ServoEvent& e, std::int64_t now_ns) noexcept {
  const std::int64_t t = e.stamp_ns > 0 ? e.stamp_ns : now_ns;
  switch (e.type) {
    case EventType::kEnable:
      if (state_ == SafetyState::kDisabled && !shutdown_.load(std::memory_order_acquire)) {
        if (hal_.enable() == hal::HalStatus::kOk) {
          limiter_.reset();
          disable_pending_ = false;
          hal_disabled_after_fault_ = false;
          hal_disabled_ = false;
          clear_commands(t);
          enter(SafetyState::kReady, Reason::kNone);
        }
      }
      break;
    case EventType::kDisable:
      if (state_ == SafetyState::kDisabled) break;
      disable_pending_ = true;
      if (state_ != SafetyState::kFault) enter(SafetyState::kHold, Reason::kUserHold);
      break;
    case EventType::kEstop:
      request_estop(t);  // latched below, with the requests that came without the queue
      break;
    case EventType::kReset:
      if (shutdown_.load(std::memory_order_acquire)) break;
      // A faulted arm still braking keeps its latch and its fault until it has stopped.
      if (state_ == SafetyState::kFault && !limiter_.stopped()) break;
      estop_cleared_ns_ = std::max(estop_cleared_ns_, t);
      estop_ = estop_request_ns_.load(std::memory_order_acquire) > estop_cleared_ns_;
      clear_commands(t);  // a reset never re-drives an earlier goal or jog
      if (estop_) break;  // an e-stop requested after this reset stays latched
      if (state_ == SafetyState::kHold) {
        enter(SafetyState::kReady, Reason::kNone);
      } else if (state_ == SafetyState::kFault && limiter_.stopped()) {
        hal_.disable();
        if (hal_.enable() == hal::HalStatus::kOk) {
          read_errors_in_row_ = 0;
          write_errors_in_row_ = 0;
          frozen_travel_.fill(0.0);
          hal_disabled_after_fault_ = false;
          hal_disabled_ = false;
          recorder_.release();
          state_ = SafetyState::kReady;
          reason_ = Reason::kNone;
        }
      }
      break;
    case EventType::kHold:
      if (state_ == SafetyState::kReady || state_ == SafetyState::kEnabled) {
        enter(SafetyState::kHold, Reason::kUserHold);
      }
      break;
  }
}

bool ServoLoop::read_and_validate(std::int64_t now_ns) noexcept {
  const bool active = state_ != SafetyState::kDisabled;
  if (last_stamp_change_ns_ == 0) last_stamp_change_ns_ = now_ns;
  const hal::HalStatus st = hal_.read(hal_state_);
  snap_.hal_fault_code = hal_state_.fault_code;

  if (st == hal::HalStatus::kIoError || st == hal::HalStatus::kTimeout ||
      st == hal::HalStatus::kDisabled) {
    ++counters_.hal_read_errors;
    if (++read_errors_in_row_ >= options_.hal_error_limit && active) fault(Reason::kHalReadError);
    return false;
  }
  read_errors_in_row_ = 0;

  bool fresh = st != hal::HalStatus::kStale;
  if (hal_state_.stamp_ns != last_stamp_ns_) {
    last_stamp_ns_ = hal_state_.stamp_ns;
    last_stamp_change_ns_ = now_ns;
  } else {
    fresh = false;
  }
  if (!fresh) {
    ++counters_.hal_stale_reads;
    if (now_ns - last_stamp_change_ns_ > hal_stale_ns_ && active) fault(Reason::kHalStale);
    return false;
  }

  for (int j = 0; j < dof_; ++j) {
    if (!std::isfinite(hal_state_.position[j]) || !std::isfinite(hal_state_.velocity[j])) {
      ++counters_.non_finite_inputs;
      if (active) fault(Reason::kNonFiniteInput);
      return false;
    }
  }
  if (st == hal::HalStatus::kFault || hal_state_.state == hal::DeviceState::kFault) {
    if (active) fault(Reason::kHalFault);
  }
  for (int j = 0; j < dof_; ++j) {
    const auto& lim = arm_.limits[static_cast<std::size_t>(j)];
    if (lim.continuous) continue;
    const double p = hal_state_.position[j];
    if ((p < lim.pos_min - 1e-3 || p > lim.pos_max + 1e-3) && active) {
      fault(Reason::kPositionOutOfRange);
    }
  }
  // Frozen encoder: commanded motion without any change of the reading. Only while the device
  // says it follows commands (kEnabled): a drive still enabling or in quick stop does not move.
  if (have_state_ && options_.frozen_travel_rad > 0.0) {
    const double dt = static_cast<double>(now_ns - last_valid_ns_) * 1e-9;
    const bool following = hal_state_.state == hal::DeviceState::kEnabled;
    for (int j = 0; j < dof_; ++j) {
      if (!following || hal_state_.position[j] != q_[j]) {
        frozen_travel_[j] = 0.0;
      } else {
        frozen_travel_[j] += std::abs(command_.velocity[j]) * dt;
        if (frozen_travel_[j] > options_.frozen_travel_rad && active) fault(Reason::kEncoderFrozen);
      }
    }
  }
  last_valid_ns_ = now_ns;
  q_ = hal_state_.position;
  dq_ = hal_state_.velocity;
  have_state_ = true;
  return true;
}

void ServoLoop::step(std::int64_t now_ns) noexcept {
  ++counters_.cycles;
  now_ns_ = now_ns;
  const bool was_fault = state_ == SafetyState::kFault;

  // 1. Events, the lock-free requests (e-stop, cancel, hold), then the shutdown request.
  ServoEvent ev;
  while (events_.try_pop(ev)) handle_event(ev, now_ns);
  if (estop_request_ns_.load(std::memory_order_acquire) > estop_cleared_ns_) {
    if (!estop_) clear_commands(now_ns);
    estop_ = true;
    if (state_ != SafetyState::kFault && state_ != SafetyState::kDisabled) {
      enter(SafetyState::kHold, Reason::kEstop);
    }
  }
  goal_floor_ns_ = std::max(goal_floor_ns_, cancel_request_ns_.load(std::memory_order_acquire));
  if (const std::int64_t h = hold_request_ns_.load(std::memory_order_acquire); h > hold_seen_ns_) {
    hold_seen_ns_ = h;
    clear_commands(h);
    if (state_ == SafetyState::kReady || state_ == SafetyState::kEnabled) {
      enter(SafetyState::kHold, Reason::kUserHold);
    }
  }
  if (shutdown_.load(std::memory_order_acquire) && state_ != SafetyState::kFault &&
      state_ != SafetyState::kDisabled) {
    enter(SafetyState::kHold, Reason::kShutdown);
  }

  // 2. HAL read and validation.
  const bool valid = read_and_validate(now_ns);

  // 3. F/T pipeline on a new sample.
  if (ft_ != nullptr && valid) {
    if (ft_->read(wrench_) == hal::HalStatus::kOk && wrench_.stamp_ns != last_wrench_stamp_) {
      last_wrench_stamp_ = wrench_.stamp_ns;
      ++counters_.ft_samples;
      for (std::size_t i = 0; i < 3; ++i) {
        snap_.wrench_raw[i] = wrench_.force[i];
        snap_.wrench_raw[i + 3] = wrench_.torque[i];
      }
      snap_.ft_sample_count = counters_.ft_samples;
      arm_.chain.forward(std::span<const double>(q_.data(), static_cast<std::size_t>(dof_)), fk_);
      if (ft_pipeline_->process(wrench_, fk_)) {
        snap_.ft_valid = true;
        snap_.wrench = ft_pipeline_->filtered();
      } else {
        ++counters_.ft_rejected;
      }
    }
    const std::int64_t tare_req = tare_request_ns_.load(std::memory_order_acquire);
    if (tare_req > tare_seen_ns_ && ft_pipeline_->tare()) tare_seen_ns_ = tare_req;
    const WeightEstimate& w = ft_pipeline_->weight();
    snap_.weight_valid = w.valid;
    snap_.held_mass_g = w.held_g;
    snap_.tare_g = w.tare_g;
    snap_.flow_gps = w.flow_gps;
  }

  // 4. Command selection and the staleness watchdog. Motion authority: a setpoint or a plan's
  // goal stamped before its floor is void; the latest command kind wins (a valid jog newer
  // than the goal cancels the goal; a valid plan for a goal newer than the jog voids the jog).
  if (setpoints_.update()) {
    const Setpoint& sp = setpoints_.read();
    bool finite = true;
    for (int j = 0; j < dof_; ++j) finite = finite && std::isfinite(sp.velocity[j]);
    if (finite) {
      setpoint_ = sp;
      if (sp.stamp_ns >= jog_floor_ns_) goal_floor_ns_ = std::max(goal_floor_ns_, sp.stamp_ns + 1);
    } else {
      ++counters_.non_finite_inputs;  // rejected; the previous setpoint ages out normally
    }
  }
  if (plans_.update()) {
    const Plan& p = plans_.read();
    bool ok = p.steps > 0 && p.steps <= kMaxPlanSteps && std::isfinite(p.dt) && p.dt > 0.0;
    for (int k = 0; ok && k < p.steps; ++k) {
      for (int j = 0; j < dof_; ++j)
        ok = ok && std::isfinite(p.velocity[static_cast<std::size_t>(k)][j]);
    }
    if (!ok) {
      ++counters_.plans_rejected;
    } else if (p.goal_stamp_ns <= 0 || p.goal_stamp_ns < goal_floor_ns_) {
      ++counters_.plans_void;
    } else {
      plan_ = p;
      jog_floor_ns_ = std::max(jog_floor_ns_, p.goal_stamp_ns + 1);
    }
  }
  auto is_fresh = [&](std::int64_t stamp) {
    const std::int64_t age = now_ns - stamp;
    return stamp != 0 && age <= staleness_ns_ && age >= -staleness_ns_;
  };
  const bool sp_fresh = setpoint_.stamp_ns >= jog_floor_ns_ && is_fresh(setpoint_.stamp_ns);
  const bool plan_fresh = plan_.steps > 0 && plan_.goal_stamp_ns > 0 &&
                          plan_.goal_stamp_ns >= goal_floor_ns_ && is_fresh(plan_.stamp_ns);
  const bool use_plan = plan_fresh && (!sp_fresh || plan_.goal_stamp_ns > setpoint_.stamp_ns);
  const bool fresh = sp_fresh || plan_fresh;
  const bool can_run = !estop_ && !disable_pending_ && !shutdown_.load(std::memory_order_acquire) &&
                       !force_stop_.load(std::memory_order_acquire);
  // Leaving Ready needs an input given after the enable/reset (the floors): a stream from before
  // an e-stop or fault does not restart the arm.
  if (fresh && can_run && have_state_ &&
      (state_ == SafetyState::kReady ||
       (state_ == SafetyState::kHold &&
        (reason_ == Reason::kStaleCommand || reason_ == Reason::kPlannerFailure)))) {
    enter(SafetyState::kEnabled, Reason::kNone);
  } else if (state_ == SafetyState::kEnabled && !fresh) {
    ++counters_.stale_transitions;
    enter(SafetyState::kHold, planner_failing_.load(std::memory_order_acquire)
                                  ? Reason::kPlannerFailure
                                  : Reason::kStaleCommand);
  }
  hal::JointArray target{};
  if (state_ == SafetyState::kEnabled) {
    if (use_plan) {
      const auto k = std::clamp<std::int64_t>(
          static_cast<std::int64_t>(static_cast<double>(now_ns - plan_.stamp_ns) * 1e-9 / plan_.dt),
          0, plan_.steps - 1);
      target = plan_.velocity[static_cast<std::size_t>(k)];
    } else {
      target = setpoint_.velocity;
    }
  }
  if (force_stop_.load(std::memory_order_acquire) && state_ == SafetyState::kEnabled) {
    enter(SafetyState::kHold, Reason::kShutdown);
    target.fill(0.0);
  }
  const bool full_decel =
      state_ == SafetyState::kEnabled || force_stop_.load(std::memory_order_acquire);
  const double accel_scale = full_decel ? 1.0 : options_.stop_decel_scale;

  // 5. Limiter (position, velocity, acceleration, jerk), from the last valid state. Anything but
  // Enabled is a stop: from its first cycle no joint's commanded speed increases.
  if (state_ != SafetyState::kDisabled && have_state_) {
    const LimiterMode mode =
        state_ == SafetyState::kEnabled ? LimiterMode::kTrack : LimiterMode::kStop;
    limiter_.step(target, q_, dq_, accel_scale, mode, command_.velocity);
  } else {
    limiter_.reset();
    command_.velocity.fill(0.0);
  }

  // 6. Never write a non-finite command.
  for (int j = 0; j < hal::kMaxJoints; ++j) {
    if (!std::isfinite(command_.velocity[j])) {
      ++counters_.non_finite_commands;
      fault(Reason::kNonFiniteCommand);
      limiter_.reset();
      command_.velocity.fill(0.0);
      break;
    }
  }

  // 7. The stop state for devices with a stop function of their own (CiA 402 quick stop), then
  // the HAL write.
  const hal::StopRequest stop =
      estop_ ? hal::StopRequest::kEstop
             : (state_ == SafetyState::kHold ? hal::StopRequest::kHold : hal::StopRequest::kNone);
  if (stop != stop_sent_) {
    hal_.request_stop(stop);
    stop_sent_ = stop;
  }
  command_.stamp_ns = now_ns;
  command_.seq = counters_.cycles;
  if (state_ != SafetyState::kDisabled && have_state_ && !hal_disabled_after_fault_ &&
      !hal_disabled_) {
    if (hal_.write(command_) != hal::HalStatus::kOk) {
      ++counters_.hal_write_errors;
      if (++write_errors_in_row_ >= options_.hal_error_limit) fault(Reason::kWriteFailed);
    } else {
      write_errors_in_row_ = 0;
    }
  }
  if (state_ == SafetyState::kFault && limiter_.stopped() && !hal_disabled_after_fault_) {
    hal_.disable();
    hal_disabled_after_fault_ = true;
  }
  if (disable_pending_ && state_ != SafetyState::kDisabled && limiter_.stopped()) {
    hal_.disable();
    disable_pending_ = false;
    state_ = SafetyState::kDisabled;
    reason_ = Reason::kNone;
  }

  // 8. Flight recorder (frozen right after the cycle that entered Fault).
  FlightRecord rec;
  rec.cycle = counters_.cycles;
  rec.stamp_ns = now_ns;
  rec.state = state_;
  rec.reason = reason_;
  rec.q = hal_state_.position;
  rec.dq = hal_state_.velocity;
  rec.command = command_.velocity;
  rec.hal_fault_code = hal_state_.fault_code;
  recorder_.append(rec);
  if (!was_fault && state_ == SafetyState::kFault) recorder_.freeze();

  // 9. Snapshot.
  snap_.cycle = counters_.cycles;
  snap_.stamp_ns = now_ns;
  snap_.state = state_;
  snap_.reason = reason_;
  snap_.estop_latched = estop_;
  snap_.position = q_;
  snap_.velocity = dq_;
  snap_.command = command_.velocity;
  snap_.command_accel = limiter_.acceleration();
  snap_.plan_seq = plan_.seq;
  snap_.setpoint_seq = setpoint_.seq;
  snap_.setpoint_stamp_ns = setpoint_.stamp_ns;
  snap_.goal_floor_ns = goal_floor_ns_;
  snap_.jog_floor_ns = jog_floor_ns_;
  snap_.plan_goal_stamp_ns = plan_.goal_stamp_ns;
  snap_.plan_goal_seq = plan_.goal_seq;
  counters_.events_dropped = events_dropped_.load(std::memory_order_relaxed);
  snap_.counters = counters_;
  snapshots_.write(snap_);
  planner_snapshots_.write(snap_);
}

}  // namespace sai::rt
