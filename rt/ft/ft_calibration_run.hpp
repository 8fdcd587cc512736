// The `sai-rt --calibrate-ft` procedure: drives the arm, through its running ServoLoop (so every
// servo limit applies), to a set of static wrist orientations, averages the raw F/T samples at
// each after settling, and fits the calibration (ft_calibration.hpp). Runs on a non-RT thread.
#pragma once

#include <atomic>
#include <functional>
#include <vector>

#include "rt/ft/ft_calibration.hpp"
#include "rt/servo/servo_loop.hpp"

namespace sai::rt {

struct FtCalibrationRunOptions {
  int poses = 14;                   // >= 12
  double reach_tolerance = 0.02;    // rad; the pose used is the measured one, averaged
  double settle_s = 0.3;            // wait after reaching a pose
  double average_s = 0.6;           // averaging window per pose
  double max_speed_fraction = 0.8;  // of each joint's vel_max
  double pose_timeout_s = 8.0;
};

// Joint configurations spreading the wrist orientation: home plus offsets on the last three
// joints, kept inside position limits.
std::vector<hal::JointArray> calibration_poses(const robot::ArmModel& arm, int count);

// `stop` aborts (e.g. on SIGINT). `log` receives one line per pose.
Result<FtCalibration> run_ft_calibration(ServoLoop& loop, const FtCalibrationRunOptions& options,
                                         const std::atomic<bool>& stop,
                                         const std::function<void(const std::string&)>& log);

}  // namespace sai::rt
