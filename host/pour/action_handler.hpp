// The action handler of PourNet (Algorithm 4, dissertation §6.5.7): turns a controller's 2-D
// action (rotation speed omega, translation speed r) into the next pivot position and tilt of the
// pouring container. One implementation for the learning environment (sim/pour/pour_env.cpp) and
// the pour task of sai-host (host/pour/pour_task.hpp).
//   * not above the receiver (pivot farther than a quarter of the receiver's inner radius from
//     the pour position in x or y): move up first while the container's bottom is less than 1 cm
//     above the receiver's rim, else horizontally towards the pour position, at |r| (clamped);
//     tilt back towards upright at the maximum rotation speed while moving;
//   * above it, with the stop rule: tilt by omega*dt (clamped to [0, max_tilt]) while the weight
//     is below target - tolerance; once it is reached (latched: `filled`), tilt back at
//     max(|omega|, 0.5) rad/s;
//   * above it, without the stop rule (open-loop controllers): tilt by omega*dt.
// Pure and allocation-free.
#pragma once

#include <Eigen/Core>

#include "host/pour/mlp_policy.hpp"

namespace sai::host::pour {

struct HandlerGeometry {
  Eigen::Vector3d pour_position = Eigen::Vector3d::Zero();  // pivot position for pouring
  double receiver_inner_radius = 0.045;                     // m
  double receiver_top_z = 0.084;                            // rim height (world z), m
  double source_clearance = 0.039;  // pivot height above the source's outer bottom, m
};

struct HandlerLimits {
  double tolerance_g = 5.0;  // Delta L_w
  double max_rotation_speed = 1.5;
  double max_translation_speed = 0.2;
  double max_tilt_rad = 2.4;
  bool stop_rule = true;
};

struct HandlerState {
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
  double tilt = 0.0;
  bool filled = false;  // the stop rule fired (latched)
  bool above = false;   // the pivot was above the receiver at this step
};

// The pour position (Algorithm 4's T): the pivot, at height `pivot_z`, from which the lip's
// stream lands in the receiver: the lip is about (inner radius + (depth - grasp height) / 4)
// ahead of the pivot mid-pour, along +x (the pouring direction).
Eigen::Vector3d pour_position(const Eigen::Vector3d& receiver_position,
                              double source_inner_diameter, double source_depth,
                              double grasp_height, double pivot_z);

// One step of dt: the state after applying `action` with the weight `weight_g` measured now.
HandlerState apply_action(const HandlerGeometry& geometry, const HandlerLimits& limits,
                          const HandlerState& state, const PourCommand& action, double weight_g,
                          double target_g, double dt);

}  // namespace sai::host::pour
