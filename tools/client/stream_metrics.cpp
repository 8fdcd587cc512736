#include "tools/client/stream_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace sai::client {

namespace {
double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}
}  // namespace

StreamMetrics::StreamMetrics(std::string arm, std::vector<TrajectorySample> path,
                             double drop_start_s, double drop_end_s)
    : arm_(std::move(arm)), path_(std::move(path)), drop_t0_(drop_start_s), drop_t1_(drop_end_s) {}

void StreamMetrics::observe(const v1::Frame& frame, double tt) {
  if (frame.has_skill_status())
    observe_skill(frame.skill_status(), tt);
  else if (frame.has_robot_state())
    observe_state(frame.robot_state(), tt);
}

void StreamMetrics::observe_skill(const v1::SkillStatus& ss, double tt) {
  if (r_.modes.empty() || r_.modes.back() != ss.mode()) r_.modes.push_back(ss.mode());
  // The skill that drove the robot: the first one in the dropout window (other, spurious
  // dropouts, e.g. the sender stalling, may switch to other skills later), else the last.
  const bool in_drop = drop_t0_ >= 0.0 && tt >= drop_t0_ && tt < drop_t1_;
  if (!ss.skill().empty() && ss.mode() != "direct" && !skill_in_drop_) {
    r_.skill = ss.skill();
    skill_in_drop_ = in_drop;
  }
  r_.switch_latency_max_us = std::max(r_.switch_latency_max_us, ss.switch_latency_us());
  r_.switch_step_max = std::max(r_.switch_step_max, ss.switch_step_max());
  r_.dropouts = std::max<std::uint64_t>(r_.dropouts, ss.dropouts());
}

void StreamMetrics::observe_state(const v1::RobotState& rs, double tt) {
  const v1::ArmState* a = nullptr;
  for (const auto& x : rs.arms()) {
    if (x.arm() == arm_) {
      a = &x;
      break;
    }
  }
  if (a == nullptr) return;
  const auto& p = a->ee_pose().position();
  const std::array<double, 3> ee{p.x(), p.y(), p.z()};
  // "around" = the dropout window plus 2 s after it (the hand-back).
  const bool around = streaming_ && drop_t0_ >= 0.0 && tt >= drop_t0_ && tt < drop_t1_ + 2.0;
  const bool inside = around && tt < drop_t1_;
  if (inside) {
    if (last_ee_) r_.drop_travel_m += dist(ee, *last_ee_);
    r_.drop_path_error_max_m = std::max(r_.drop_path_error_max_m, distance_to_path(path_, ee));
  }
  last_ee_ = ee;
  std::optional<std::array<double, 3>> goal;
  if (a->goal_active()) {
    const auto& g = a->goal().position();
    goal = std::array<double, 3>{g.x(), g.y(), g.z()};
    if (inside) {
      r_.drop_goal_path_error_max_m =
          std::max(r_.drop_goal_path_error_max_m, distance_to_path(path_, *goal));
    }
    if (around && last_goal_)
      r_.goal_step_max_m = std::max(r_.goal_step_max_m, dist(*goal, *last_goal_));
    last_goal_ = goal;
  }
  if (streaming_) {
    path_err_.push_back(distance_to_path(path_, ee));
    if (goal) lag_err_.push_back(dist(ee, *goal));
  }
  if (a->goal_seq() != last_goal_seq_ && a->goal_sample_stamp_ns() != 0) {
    last_goal_seq_ = a->goal_seq();
    deliver_us_.push_back(
        static_cast<double>(a->goal_received_stamp_ns() - a->goal_sample_stamp_ns()) * 1e-3);
  }
}

StreamReport StreamMetrics::report() const {
  StreamReport r = r_;
  r.telemetry = path_err_.size();
  double sq = 0.0;
  for (double e : path_err_) {
    sq += e * e;
    r.path_error_max_m = std::max(r.path_error_max_m, e);
  }
  r.path_error_rms_m =
      path_err_.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(path_err_.size()));
  r.lag_m = stats::summarize(lag_err_);
  r.delivery_us = stats::summarize(deliver_us_);
  return r;
}

}  // namespace sai::client
