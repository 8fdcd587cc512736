// Small arm models for servo tests that need no YAML: a planar-ish 3-joint DH chain with
// configurable limits.
#pragma once

#include <string>
#include <vector>

#include "shared/robot/robot_model.hpp"

namespace sai::test {

inline robot::ArmModel make_test_arm(int dof = 3, bool continuous = false, double vel = 1.0,
                                     double acc = 5.0, double jerk = 200.0, double pos = 1.5) {
  std::vector<kinematics::DhRow> rows;
  for (int i = 0; i < dof; ++i) {
    kinematics::DhRow r;
    // Not "j" + std::to_string(i): gcc 12 at -O3 (Release) reports a false -Wrestrict inside
    // operator+(const char*, std::string&&) (GCC bug 105329); appending is the same string.
    r.name = "j";
    r.name += std::to_string(i);
    r.a = 0.3;
    r.alpha = (i % 2 == 0) ? 1.5707963267948966 : 0.0;
    rows.push_back(r);
  }
  robot::ArmModel arm;
  arm.name = "test";
  arm.chain = *kinematics::Chain::from_dh(rows, Eigen::Isometry3d::Identity(),
                                          Eigen::Isometry3d::Identity());
  for (int i = 0; i < dof; ++i) {
    robot::JointLimits l;
    l.continuous = continuous;
    l.pos_min = -pos;
    l.pos_max = pos;
    l.vel_max = vel;
    l.acc_max = acc;
    l.jerk_max = jerk;
    arm.limits.push_back(l);
  }
  arm.home.assign(static_cast<std::size_t>(dof), 0.0);
  return arm;
}

}  // namespace sai::test
