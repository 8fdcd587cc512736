// StreamMetrics: what the robot did while an operator streamed a teleop trajectory, measured
// from the telemetry one client sees (the metrics of `saictl stream`, for GUI writers too).
//
// Feed every telemetry frame to observe() with the trajectory time at which it arrived (seconds
// since playback started; negative before). Promises:
//  * tracking: while streaming (set_streaming), the end effector's distance to the streamed path
//    (rms, max) and its distance to the active goal (the lag behind the latest sample, p50);
//  * delivery: per new goal sequence number, goal_received_stamp - goal_sample_stamp (operator
//    sample -> sai-rt planner input), p50 / p99 by shared/stats' nearest rank;
//  * dropout window [drop_start_s, drop_end_s) (none when drop_start_s < 0): the end effector's
//    travel and largest distance to the path inside it, the goals' largest distance to the path
//    inside it, and the largest goal step from its start until 2 s after its end (the hand-back);
//  * shared mode (SkillStatus frames): the sequence of modes, the skill that drove the robot (the
//    first one seen in the dropout window, else the last), the largest switch latency and step,
//    the dropout count.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "proto/codec.hpp"
#include "shared/stats/percentile.hpp"
#include "tools/client/trajectory.hpp"

namespace sai::client {

struct StreamReport {
  std::size_t telemetry = 0;  // robot states seen while streaming
  double path_error_rms_m = 0.0;
  double path_error_max_m = 0.0;
  stats::Percentiles lag_m;        // end effector -> active goal
  stats::Percentiles delivery_us;  // operator sample -> sai-rt planner input
  double drop_travel_m = 0.0;
  double drop_path_error_max_m = 0.0;
  double drop_goal_path_error_max_m = 0.0;
  double goal_step_max_m = 0.0;
  std::vector<std::string> modes;
  std::string skill;
  std::uint64_t dropouts = 0;
  double switch_latency_max_us = 0.0;
  double switch_step_max = 0.0;
};

class StreamMetrics {
 public:
  StreamMetrics(std::string arm, std::vector<TrajectorySample> path, double drop_start_s,
                double drop_end_s);

  void set_streaming(bool on) { streaming_ = on; }
  void observe(const v1::Frame& frame, double trajectory_time_s);
  StreamReport report() const;

 private:
  void observe_skill(const v1::SkillStatus& s, double tt);
  void observe_state(const v1::RobotState& rs, double tt);

  std::string arm_;
  std::vector<TrajectorySample> path_;
  double drop_t0_;
  double drop_t1_;
  bool streaming_ = false;
  std::vector<double> path_err_, lag_err_, deliver_us_;
  std::uint64_t last_goal_seq_ = 0;
  std::optional<std::array<double, 3>> last_ee_, last_goal_;
  bool skill_in_drop_ = false;
  StreamReport r_;
};

}  // namespace sai::client
