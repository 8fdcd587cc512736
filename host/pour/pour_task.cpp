#include "host/pour/pour_task.hpp"

#include <algorithm>
#include <cmath>

namespace sai::host::pour {

namespace {
constexpr double kPlannerFailureS = 3.0;
constexpr double kResendS = 1.0;

std::int64_t to_ns(double s) { return static_cast<std::int64_t>(s * 1e9); }
}  // namespace

const char* to_string(PourPhase p) {
  switch (p) {
    case PourPhase::kApproach:
      return "approach";
    case PourPhase::kWeigh:
      return "weigh";
    case PourPhase::kPour:
      return "pour";
    case PourPhase::kTiltBack:
      return "tilt_back";
    case PourPhase::kSettle:
      return "settle";
    case PourPhase::kRetreat:
      return "retreat";
    case PourPhase::kDone:
      return "done";
    case PourPhase::kCancelled:
      return "cancelled";
    case PourPhase::kAborted:
      return "aborted";
  }
  return "unknown";
}

PourTask::PourTask(PourSpec spec, std::unique_ptr<PourController> controller, PourSettings settings,
                   std::int64_t now_ns, double average_error_g)
    : spec_(std::move(spec)),
      controller_(std::move(controller)),
      settings_(std::move(settings)),
      average_error_g_(average_error_g),
      start_ns_(now_ns),
      phase_ns_(now_ns) {
  controller_->reset();
}

void PourTask::on_state(const ArmSnapshot& s) {
  const bool new_sample = !state_ || s.cycle != state_->cycle;
  state_ = s;
  if (!new_sample || !s.weight_valid) return;
  if (phase_ != PourPhase::kPour && phase_ != PourPhase::kTiltBack) {
    held_window_.clear();
    return;
  }
  const double t = static_cast<double>(s.stamp_ns != 0 ? s.stamp_ns : s.received_ns) * 1e-9;
  if (!held_window_.empty() && t <= held_window_.back().first) return;
  held_window_.emplace_back(t, s.held_mass_g);
  while (held_window_.size() > 2 && t - held_window_.front().first > settings_.flow_window_s) {
    held_window_.pop_front();
  }
}

double PourTask::outflow_gps() const {
  const std::size_t n = held_window_.size();
  if (n < 3) return 0.0;
  const double t0 = held_window_.front().first;
  double st = 0.0, sm = 0.0;
  for (const auto& [t, m] : held_window_) {
    st += t - t0;
    sm += m;
  }
  const double mt = st / static_cast<double>(n), mm = sm / static_cast<double>(n);
  double num = 0.0, den = 0.0;
  for (const auto& [t, m] : held_window_) {
    num += (t - t0 - mt) * (m - mm);
    den += (t - t0 - mt) * (t - t0 - mt);
  }
  return den > 0.0 ? -num / den : 0.0;
}

double PourTask::measured_tilt() const {
  if (!state_) return 0.0;
  const Eigen::Vector3d axis = frame_.linear().transpose() * (state_->ee.linear() * axis_in_ee_);
  return std::atan2(axis.x(), axis.z());
}

Eigen::Vector3d PourTask::measured_pivot() const {
  if (!state_) return Eigen::Vector3d::Zero();
  return frame_.inverse() * (state_->ee * pivot_in_ee_);
}

Eigen::Isometry3d PourTask::ee_goal(const Eigen::Vector3d& pivot_in_frame, double tilt) const {
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(tilt, frame_.linear().col(1)).toRotationMatrix() * ee0_.linear();
  Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
  g.linear() = rot;
  g.translation() = frame_ * pivot_in_frame - rot * pivot_in_ee_;
  return g;
}

Eigen::Vector3d PourTask::goal_pivot(const Eigen::Vector3d& pivot_in_frame, double tilt) const {
  constexpr double kLipFarthest = 0.7853981633974483;  // pi / 4: the lip's farthest reach
  if (!settings_.lip_over_receiver || tilt <= kLipFarthest) return pivot_in_frame;
  // The lip (inner rim on the spout side) ahead of the pivot at this tilt, in the pour frame.
  const ContainerGeometry& c = spec_.container;
  const double lip_ahead =
      0.5 * c.inner_diameter * std::cos(tilt) + (c.depth - settings_.grasp_height) * std::sin(tilt);
  Eigen::Vector3d p = pivot_in_frame;
  p.x() = std::max(p.x(), -lip_ahead);  // the frame's origin is the receiver's centre
  return p;
}

void PourTask::limit_reach() {
  const robot::ArmModel* arm = spec_.arm_model;
  if (arm == nullptr || settings_.reach_min_singular_value <= 0.0 || !state_ ||
      static_cast<int>(state_->joints.size()) != arm->chain.dof()) {
    return;
  }
  const Eigen::Vector3d pivot = cmd_.pivot;
  reach_ = reachable_tilt(
      *arm, state_->joints, [&](double t) { return ee_goal(goal_pivot(pivot, t), t); },
      limits_.max_tilt_rad, settings_.reach_min_singular_value);
  limits_.max_tilt_rad = std::max(0.0, std::min(limits_.max_tilt_rad, reach_->tilt_rad));
}

void PourTask::enter(PourPhase p, std::int64_t now_ns, const std::string& reason) {
  if (final(p) && !final(phase_)) {
    end_ns_ = now_ns;
    if (!have_final_ && state_ && phase_ != PourPhase::kApproach && phase_ != PourPhase::kWeigh) {
      final_g_ = measured_g();
      have_final_ = true;
    }
  }
  phase_ = p;
  phase_ns_ = now_ns;
  if (!reason.empty()) reason_ = reason;
}

void PourTask::fail(const std::string& reason, std::int64_t now_ns, TaskOutput& out) {
  out.goal.reset();
  out.cancel_goal = true;
  enter(PourPhase::kAborted, now_ns, reason);
}

void PourTask::abort(const std::string& reason, std::int64_t now_ns) {
  if (final(phase_)) return;
  enter(PourPhase::kAborted, now_ns, reason);
}

void PourTask::cancel(std::int64_t now_ns) {
  if (final(phase_)) return;
  cancel_requested_ = true;
  reason_ = "operator";
  (void)now_ns;
}

void PourTask::setup(std::int64_t now_ns, TaskOutput& out) {
  const ArmSnapshot& s = *state_;
  ee0_ = s.ee;
  Eigen::Vector3d ahead = s.ee.translation() - s.base;
  ahead.z() = 0.0;
  if (ahead.norm() < 1e-3) ahead = Eigen::Vector3d::UnitX();
  ahead.normalize();
  const ContainerGeometry& c = spec_.container;
  const double offset = settings_.grasp_offset_m > 0.0 ? settings_.grasp_offset_m
                                                       : 0.5 * c.inner_diameter + c.wall_thickness;
  const Eigen::Vector3d pivot0 = s.ee.translation() + offset * ahead;
  pivot_in_ee_ = s.ee.inverse() * pivot0;
  axis_in_ee_ = s.ee.linear().transpose() * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d receiver = pivot0 + settings_.receiver_ahead_m * ahead;
  receiver.z() = settings_.table_z;
  if (spec_.receiver_position) receiver = *spec_.receiver_position;
  frame_.linear().col(0) = ahead;
  frame_.linear().col(1) = Eigen::Vector3d::UnitZ().cross(ahead);
  frame_.linear().col(2) = Eigen::Vector3d::UnitZ();
  frame_.translation() = receiver;

  const ContainerGeometry& r = spec_.receiver;
  geometry_.receiver_inner_radius = 0.5 * r.inner_diameter;
  geometry_.receiver_top_z = r.bottom_thickness + r.depth;
  geometry_.source_clearance = (c.depth - settings_.grasp_height) + c.bottom_thickness;
  const double z0 = (frame_.inverse() * pivot0).z();
  const double z_min = geometry_.receiver_top_z + 0.015 + geometry_.source_clearance;
  const double z_pour = settings_.pour_height_m > 0.0 ? settings_.pour_height_m : z0;
  geometry_.pour_position = pour_position(Eigen::Vector3d::Zero(), c.inner_diameter, c.depth,
                                          settings_.grasp_height, std::max(z_pour, z_min));
  limits_.tolerance_g = settings_.tolerance_g;
  limits_.max_rotation_speed = settings_.max_rotation_speed;
  limits_.max_translation_speed = settings_.max_translation_speed;
  limits_.max_tilt_rad = settings_.max_tilt_rad;
  limits_.stop_rule = controller_->uses_stop_rule();
  cmd_ = HandlerState{};
  cmd_.pivot = geometry_.pour_position;

  TaskOutput::Obstacle o;
  const double h = r.bottom_thickness + r.depth;
  o.centre = frame_ * Eigen::Vector3d(0.0, 0.0, 0.5 * h);
  o.radius = 0.5 * r.inner_diameter + r.wall_thickness;
  o.length = h;
  out.obstacle = o;
  out.goal = ee_goal(geometry_.pour_position, 0.0);
  twin_poured0_ = s.twin_poured_g.value_or(0.0);
  twin_spilled0_ = s.twin_spilled_g.value_or(0.0);
  last_goal_ns_ = now_ns;
}

TaskOutput PourTask::tick(std::int64_t now_ns) {
  TaskOutput out;
  if (final(phase_)) return out;
  if (!state_) {
    if (now_ns - start_ns_ > to_ns(settings_.state_timeout_s)) {
      fail("rt-state-timeout: no state of arm '" + spec_.arm + "' from sai-rt", now_ns, out);
    }
    return out;
  }
  const ArmSnapshot& s = *state_;
  if (now_ns - s.received_ns > to_ns(settings_.state_timeout_s)) {
    fail("rt-state-timeout: no state from sai-rt for " + std::to_string(settings_.state_timeout_s) +
             " s",
         now_ns, out);
    return out;
  }
  if (s.estop) {
    // The e-stop has cleared the goal and latched: the cup stays where it stopped.
    fail("estop", now_ns, out);
    return out;
  }
  switch (s.safety) {
    case ArmSafety::kFault:
      fail("fault:" + s.reason, now_ns, out);
      return out;
    case ArmSafety::kDisabled:
      fail("disabled", now_ns, out);
      return out;
    case ArmSafety::kHold:
      if (s.reason == "stale-command" || s.reason == "planner-failure") {
        if (hold_since_ns_ == 0) hold_since_ns_ = now_ns;
        if (s.reason == "planner-failure" && now_ns - hold_since_ns_ > to_ns(kPlannerFailureS)) {
          fail("planner-failure:" + s.plan_failure, now_ns, out);
          return out;
        }
      } else {
        fail("hold:" + s.reason, now_ns, out);
        return out;
      }
      break;
    default:
      hold_since_ns_ = 0;
      break;
  }
  if (!set_up_) {
    setup(now_ns, out);
    set_up_ = true;
    enter(PourPhase::kApproach, now_ns);
    return out;
  }
  const bool resend = now_ns - last_goal_ns_ > to_ns(kResendS);
  if (cancel_requested_ && (phase_ == PourPhase::kApproach || phase_ == PourPhase::kWeigh ||
                            phase_ == PourPhase::kSettle || phase_ == PourPhase::kRetreat)) {
    // Upright already: stop where it is.
    out.cancel_goal = true;
    enter(PourPhase::kCancelled, now_ns, "operator");
    return out;
  }
  switch (phase_) {
    case PourPhase::kApproach: {
      const double d = (measured_pivot() - geometry_.pour_position).norm();
      if (d <= settings_.approach_tolerance_m &&
          std::abs(measured_tilt()) <= settings_.upright_tol_rad) {
        enter(PourPhase::kWeigh, now_ns);
        weigh_sum_ = 0.0;
        weigh_n_ = 0;
      } else if (now_ns - phase_ns_ > to_ns(settings_.approach_timeout_s)) {
        fail("approach-timeout: the cup is still " + std::to_string(d) +
                 " m from the pour position" +
                 (s.plan_failure.empty() ? std::string() : " (planner: " + s.plan_failure + ")"),
             now_ns, out);
      } else if (resend) {
        out.goal = ee_goal(geometry_.pour_position, 0.0);
        last_goal_ns_ = now_ns;
      }
      break;
    }
    case PourPhase::kWeigh: {
      if (s.weight_valid && s.cycle != last_cycle_) {
        weigh_sum_ += s.held_mass_g;
        ++weigh_n_;
        last_cycle_ = s.cycle;
      }
      if (now_ns - phase_ns_ >= to_ns(settings_.weigh_s)) {
        if (weigh_n_ == 0) {
          fail("no-weight: arm '" + spec_.arm +
                   "' reports no valid wrist weight (ArmState.ft_valid / held_mass_g)",
               now_ns, out);
          break;
        }
        held0_ = weigh_sum_ / weigh_n_;
        if (settings_.onset_tilt_rate_radps > 0.0) {
          const ContainerGeometry& c = spec_.container;
          const double liquid_m3 = std::max(0.0, held0_ - 1000.0 * c.mass_kg) /
                                   std::max(spec_.liquid.density, 1.0) * 1e-3;
          slow_from_rad_ = std::max(0.0, tilt_keeping_volume(c.inner_diameter, c.depth, liquid_m3,
                                                             settings_.max_tilt_rad) -
                                             settings_.onset_margin_rad);
        }
        limit_reach();
        pour_start_ns_ = now_ns;
        next_step_ns_ = now_ns;
        enter(PourPhase::kPour, now_ns);
      }
      break;
    }
    case PourPhase::kPour:
    case PourPhase::kTiltBack: {
      if (phase_ == PourPhase::kPour && !cmd_.filled &&
          now_ns - phase_ns_ > to_ns(settings_.max_pour_s)) {
        cmd_.filled = true;  // the stop rule, forced: tilt back
        reason_ = "max-pour-time";
      }
      if (phase_ == PourPhase::kTiltBack &&
          now_ns - phase_ns_ > to_ns(settings_.tilt_back_timeout_s)) {
        fail("tilt-back-timeout: tilt still " + std::to_string(measured_tilt()) + " rad", now_ns,
             out);
        break;
      }
      int steps = 0;
      while (now_ns >= next_step_ns_ && steps < 3 && !final(phase_)) {
        control_step(now_ns, out);
        next_step_ns_ += to_ns(settings_.control_period_s);
        ++steps;
      }
      if (now_ns - next_step_ns_ > to_ns(2.0 * settings_.control_period_s)) {
        next_step_ns_ = now_ns + to_ns(settings_.control_period_s);  // fell behind: skip
      }
      break;
    }
    case PourPhase::kSettle:
      if (now_ns - phase_ns_ >= to_ns(settings_.settle_s)) {
        final_g_ = measured_g();
        have_final_ = true;
        enter(PourPhase::kRetreat, now_ns);
        out.goal = ee0_;
        last_goal_ns_ = now_ns;
      } else if (resend) {
        out.goal = ee_goal(cmd_.pivot, 0.0);
        last_goal_ns_ = now_ns;
      }
      break;
    case PourPhase::kRetreat: {
      const double d = (s.ee.translation() - ee0_.translation()).norm();
      if (d <= settings_.approach_tolerance_m) {
        enter(PourPhase::kDone, now_ns);
      } else if (now_ns - phase_ns_ > to_ns(settings_.retreat_timeout_s)) {
        out.cancel_goal = true;
        enter(PourPhase::kDone, now_ns, "retreat-timeout");
      } else if (resend) {
        out.goal = ee0_;
        last_goal_ns_ = now_ns;
      }
      break;
    }
    default:
      break;
  }
  return out;
}

void PourTask::control_step(std::int64_t now_ns, TaskOutput& out) {
  const double dt = settings_.control_period_s;
  const double tilt = measured_tilt();
  const double w = measured_g();
  const double t_state =
      static_cast<double>(state_->stamp_ns != 0 ? state_->stamp_ns : state_->received_ns) * 1e-9;
  if (last_tilt_t_ >= 0.0 && t_state > last_tilt_t_ + 1e-4) {
    tilt_rate_ = (tilt - last_tilt_) / (t_state - last_tilt_t_);
  }
  if (last_tilt_t_ < 0.0 || t_state > last_tilt_t_ + 1e-4) {
    last_tilt_ = tilt;
    last_tilt_t_ = t_state;
  }
  if (cancel_requested_) {
    cmd_.tilt = std::max(0.0, cmd_.tilt - settings_.max_rotation_speed * dt);
    out.goal = ee_goal(goal_pivot(cmd_.pivot, cmd_.tilt), cmd_.tilt);
    last_goal_ns_ = now_ns;
    if (cmd_.tilt <= 1e-9 && std::abs(tilt) <= settings_.upright_tol_rad) {
      out.goal.reset();
      out.cancel_goal = true;
      enter(PourPhase::kCancelled, now_ns, "operator");
    }
    return;
  }
  PourObservation o{};
  o[0] = spec_.liquid.density / 1000.0;
  o[1] = spec_.liquid.cohesion;
  o[2] = spec_.liquid.surface_tension;
  o[3] = spec_.liquid.viscosity;
  o[4] = spec_.liquid.adhesion;
  o[5] = spec_.container.inner_diameter;
  o[6] = spec_.container.depth;
  o[7] = w;
  o[8] = spec_.target_g;
  o[9] = spec_.target_g - w;
  o[10] = average_error_g_;
  o[11] = tilt;
  PourCommand a = controller_->act(o, dt);
  // Once the stop rule fired, tilt back as fast as the handler allows: the stream goes on until
  // the cup is back below its pouring angle.
  if (cmd_.filled) a.rotation_speed = -settings_.max_rotation_speed;
  // The predictive stop: what the wrist has not seen yet (its estimate's lag) and what still
  // flows while the arm reverses count as poured for the stop rule (the controller sees w).
  // A cup still tilting forward tilts on while the arm decelerates (reversal_decel_radps2).
  const double reversal_s = settings_.reversal_decel_radps2 > 0.0
                                ? std::max(0.0, tilt_rate_) / settings_.reversal_decel_radps2
                                : 0.0;
  const double w_stop = w + std::max(0.0, outflow_gps()) * (settings_.stop_lead_s + reversal_s);
  HandlerState n = apply_action(geometry_, limits_, cmd_, a, w_stop, spec_.target_g, dt);
  // Past the onset, tilt forward no faster than the arm can take back (onset_tilt_rate_radps).
  if (n.tilt > cmd_.tilt && n.tilt > slow_from_rad_) {
    n.tilt = std::min(n.tilt,
                      std::max(slow_from_rad_, cmd_.tilt + settings_.onset_tilt_rate_radps * dt));
  }
  // The arm lags its goals: never command more than max_tilt_lead ahead of the measured tilt.
  n.tilt = std::min(n.tilt, std::max(0.0, tilt) + settings_.max_tilt_lead_rad);
  // Tilting back starts from the measured tilt, not from the lead: a goal still above the cup's
  // tilt would keep the arm tilting forward (and pouring) until the goal came back past it.
  if (n.tilt < cmd_.tilt) n.tilt = std::min(n.tilt, std::max(0.0, tilt - (cmd_.tilt - n.tilt)));
  cmd_ = n;
  max_tilt_seen_ = std::max(max_tilt_seen_, tilt);
  out.goal = ee_goal(goal_pivot(cmd_.pivot, cmd_.tilt), cmd_.tilt);
  last_goal_ns_ = now_ns;
  if (phase_ == PourPhase::kPour) {
    const bool stop = limits_.stop_rule ? cmd_.filled : (max_tilt_seen_ > 0.2 && cmd_.tilt <= 1e-6);
    if (stop) {
      cmd_.filled = true;
      enter(PourPhase::kTiltBack, now_ns);
    }
  } else if (cmd_.tilt <= 1e-9 && std::abs(tilt) <= settings_.upright_tol_rad) {
    pour_end_ns_ = now_ns;
    enter(PourPhase::kSettle, now_ns);
  }
}

PourProgress PourTask::progress(std::int64_t now_ns) const {
  PourProgress p;
  p.phase = phase_;
  p.active = !final(phase_);
  p.target_g = spec_.target_g;
  const bool weighed = pour_start_ns_ != 0;
  if (have_final_) {
    p.measured_g = final_g_;
  } else if (weighed && state_) {
    p.measured_g = measured_g();
  }
  p.error_g = weighed ? p.measured_g - spec_.target_g : 0.0;
  p.tilt_rad = set_up_ ? measured_tilt() : 0.0;
  p.elapsed_s = static_cast<double>((final(phase_) ? end_ns_ : now_ns) - start_ns_) * 1e-9;
  if (weighed) {
    const std::int64_t end = pour_end_ns_ != 0 ? pour_end_ns_ : (final(phase_) ? end_ns_ : now_ns);
    p.pour_s = static_cast<double>(end - pour_start_ns_) * 1e-9;
  }
  p.reason = reason_;
  // The twin's ground truth since the task started (approach included).
  if (set_up_ && state_ && state_->twin_spilled_g) {
    p.spilled_g = *state_->twin_spilled_g - twin_spilled0_;
  }
  if (set_up_ && state_ && state_->twin_poured_g) {
    p.poured_truth_g = *state_->twin_poured_g - twin_poured0_;
  }
  return p;
}

}  // namespace sai::host::pour
