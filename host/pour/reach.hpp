// How far the arm can tilt the cup while holding its pivot (issue 16; docs/pouring.md "Reach").
// The pour task tilts the cup about a pivot ahead of the hand; past some tilt the pose needs the
// arm at a singular configuration (on the Jaco2 at the twin's pour position: the elbow, joint 4,
// straight at pi near 1.78 rad), where no resolved-rate planner holds the position: RMRC kept the
// orientation, the pivot slid 25-40 mm back and a honey stream left the bowl. reachable_tilt()
// follows the pour's pose goals by damped least-squares IK from the arm's joint positions, one
// small tilt step at a time (the branch a resolved-rate planner takes), and returns the last tilt
// whose solution keeps the Jacobian's smallest singular value at or above min_singular_value.
// Host side, no allocation concerns (called once per pour).
#pragma once

#include <functional>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "shared/robot/robot_model.hpp"

namespace sai::host::pour {

struct ReachLimit {
  double tilt_rad = 0.0;        // the last tilt held within the limits
  double singular_value = 0.0;  // the Jacobian's smallest singular value there
  // Why it stopped: "max-tilt" (reached max_tilt), "singular" (the next step's singular value
  // below the minimum) or "unreachable" (the next step's IK did not converge).
  const char* stopped_by = "max-tilt";
};

// Damped least-squares IK from q (in/out) to `goal` (end-effector pose in the world frame).
// True when it converged within 0.5 mm and 0.005 rad.
bool solve_pose(const robot::ArmModel& arm, std::vector<double>& q, const Eigen::Isometry3d& goal,
                int max_iterations = 100);

// Smallest singular value of the arm's 6 x n end-effector Jacobian at q.
double min_singular_value(const robot::ArmModel& arm, std::span<const double> q);

// goal_of(tilt): the end-effector pose for a tilt (rad). q0: the joint positions at tilt 0
// (goal_of(0) is about the arm's pose there).
ReachLimit reachable_tilt(const robot::ArmModel& arm, std::span<const double> q0,
                          const std::function<Eigen::Isometry3d(double)>& goal_of, double max_tilt,
                          double min_singular_value, double step = 0.02);

}  // namespace sai::host::pour
