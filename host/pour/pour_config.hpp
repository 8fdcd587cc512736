// What sai-host's pour task needs to know about a pour (issue 16 §3): the liquid's features of
// PourNet's observation (density and the FleX values of config/liquids/NAME.yaml), the held
// container's geometry (config/containers/NAME.yaml), and the task's settings
// (config/host/pour.yaml). Read with the shared YAML helpers: sai-host does not link the
// simulator's loaders; errors name the file and the field.
#pragma once

#include <filesystem>
#include <string>

#include "shared/error.hpp"

namespace sai::host::pour {

struct LiquidFeatures {
  std::string name;
  double density = 1000.0;                                                        // kg/m^3
  double cohesion = 0.0, surface_tension = 0.0, viscosity = 0.0, adhesion = 0.0;  // flex:
};

struct ContainerGeometry {
  std::string name;
  double inner_diameter = 0.07, depth = 0.09, wall_thickness = 0.003, bottom_thickness = 0.004;
  double mass_kg = 0.0;  // empty container (optional field)
};

struct PourSettings {
  double control_period_s = 0.05;  // one controller step (PourEnv's), one goal to sai-rt
  double tolerance_g = 5.0;        // the stop rule's Delta L_w
  double max_rotation_speed = 1.5, max_translation_speed = 0.2, max_tilt_rad = 2.4;
  double max_tilt_lead_rad = 0.35;  // commanded tilt ahead of the measured one at most
  double grasp_height = 0.055;      // pivot (cup axis point) above the container's inner bottom
  double grasp_offset_m = 0.0;      // cup axis ahead of the tool point; 0: the outer radius
  double receiver_ahead_m = 0.10;   // default receiver: this far ahead of the cup's axis
  // Pivot height above the receiver's base while pouring (PourEnv's 0.17 m): low, so the stream
  // falls a short way and lands where the lip is. 0: keep the height the task started at.
  double pour_height_m = 0.17;
  // Past 45 deg of tilt the lip swings back towards the pivot (at 1.9 rad it is ~22 mm behind
  // where it was mid-pour): true moves the pivot forward there so that the lip never falls behind
  // the receiver's centre (a honey stream, falling straight down, left the bowl over its near rim;
  // docs/pouring.md). The handler's pour position is kept below that.
  bool lip_over_receiver = true;
  // The arm reverses a tilt slowly (the Jaco2 tilts on ~0.35 s, then back at 0.2-0.3 rad/s), so
  // the flow a fast tilt builds past the lip runs on for ~1 s (60-85 g of water at the ~150 g/s
  // a full-speed tilt reaches). > 0: past the held liquid's geometric onset tilt (where a cylinder
  // of the cup's diameter and depth holding the weighed liquid starts to spill) less
  // onset_margin_rad, the commanded tilt rises at most this fast (rad/s). 0: off.
  double onset_tilt_rate_radps = 0.15;
  double onset_margin_rad = 0.1;
  // Reach (host/pour/reach.hpp): at the pour's start the task follows its pose goals by IK from
  // the arm's joint positions and never tilts past the last tilt whose end-effector Jacobian keeps
  // its smallest singular value >= this (near a singularity no planner holds the pivot: on the
  // Jaco2, joint 4 straight at ~1.78 rad). 0: off (max_tilt_rad only).
  double reach_min_singular_value = 0.03;
  // Predictive stop (stop-rule controllers): tilt back once weight + outflow * stop_lead_s
  // reaches target - tolerance; stop_lead_s is the wrist estimate's lag plus the time the stream
  // goes on after the tilt-back goal (measured on the twin, docs/pouring.md). 0: the plain rule.
  double stop_lead_s = 0.0;
  double flow_window_s = 0.2;
  // The arm does not reverse at once: a cup still tilting forward at the stop tilts on while the
  // arm decelerates, about (measured tilt rate) / reversal_decel_radps2 s, and the stream flows
  // that much longer: the predictive stop adds outflow * that time. The Jaco2 on the twin: 0.5
  // rad/s^2 (traced: 0.07 rad/s stopped in 0.13 s, 0.27 rad/s in 0.45 s). 0: off.
  double reversal_decel_radps2 = 0.5;
  // PD baseline gains on the stack (BaselineParams::pd_kp / pd_kd; PourEnv's defaults there).
  double pd_kp = 0.012, pd_kd = 0.03;  // the outflow is the slope of the held mass over this window
  double table_z = 0.0;                // default receiver stands on z = table_z
  std::string receiver_container = "bowl";  // its geometry (obstacle for the approach)
  double approach_tolerance_m = 0.008;
  double approach_timeout_s = 25.0;
  double weigh_s = 0.6;      // held still before the pour, averaging the held mass
  double max_pour_s = 25.0;  // then the stop rule is forced
  double settle_s = 1.5;     // upright again: the last liquid lands, the filter settles
  double upright_tol_rad = 0.03;
  double tilt_back_timeout_s = 10.0;
  double retreat_timeout_s = 20.0;
  double state_timeout_s = 0.5;  // no state from sai-rt this long: abort
  double max_target_g = 1000.0;
};

Result<LiquidFeatures> load_liquid_features(const std::filesystem::path& file);
Result<ContainerGeometry> load_container_geometry(const std::filesystem::path& file);
Result<PourSettings> load_pour_settings(const std::filesystem::path& file);

}  // namespace sai::host::pour
