// CommandScript: a scripted joint-velocity sequence for sai-rt runs without a host (the demo,
// latency runs). A CSV file with header `t,v0,v1,...` (seconds, rad/s) gives keyframes,
// linearly interpolated and held after the last one; "demo" is a built-in smooth sequence
// (sinusoids with ramped amplitude on every joint, at 40 % of each joint's velocity limit).
#pragma once

#include <filesystem>
#include <span>
#include <vector>

#include "hal/types.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

class CommandScript {
 public:
  static Result<CommandScript> from_csv(const std::filesystem::path& file, int dof);
  static CommandScript demo(const robot::ArmModel& arm);

  // Velocities at time t (seconds since the start of the script).
  void velocity_at(double t, hal::JointArray& out) const;
  double duration() const { return times_.empty() ? 0.0 : times_.back(); }

 private:
  int dof_ = 0;
  std::vector<double> times_;
  std::vector<hal::JointArray> rows_;
};

}  // namespace sai::rt
