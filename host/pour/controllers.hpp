// Pouring controllers behind one interface (issue 15 §5): the PourNet policy and the classical
// baselines, all driving the same action handler (PourEnv, Algorithm 4) from the same 12-D
// observation (indices as in sim/pour/pour_env.hpp: [0] density g/ml, [5] diameter m, [6] depth
// m, [7] filtered weight g, [8] target g, [9] target - weight g, [11] tilt rad).
//   policy     PourNet's MLP (MlpPolicy), deterministic mean action
//   open_loop  tilt profile without weight feedback: tilt at a fixed speed to the angle at which
//              a cylinder of the observed diameter/depth holding `fill_ml` keeps exactly
//              fill - target/density, hold there, tilt back (no stop rule: it is open loop)
//   regulator  the RRS-PL hand-coded tilt regulator: tilt speed proportional to the remaining
//              fill (with a minimum); at the stop threshold it tilts back at full speed
//   pd         PD on the filtered weight: omega = Kp e - Kd dw/dt; the same stop threshold
//   flow       flow tracking with a predictive stop: tracks a flow reference that shrinks with
//              the remaining fill, estimates the in-flight + filter-lag mass as flow * lag, and
//              tilts back once weight + that estimate reaches the target
// act() is allocation-free for every controller.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "host/pour/mlp_policy.hpp"

namespace sai::host::pour {

struct BaselineParams {
  double max_rotation_speed = 1.5;  // rad/s (the handler's clamp)
  double translation_speed = 0.2;   // m/s towards the pour position
  double stop_threshold_g = 5.0;    // regulator / pd: at target - this, tilt back at full speed
  double fill_ml = 250.0;           // open loop: the source's known initial fill
  double open_loop_speed = 0.5;     // rad/s
  double open_loop_hold_s = 2.5;
  double regulator_speed = 0.5;       // rad/s far from the target
  double regulator_slow_g = 60.0;     // slow down over the last ... g
  double regulator_min_speed = 0.08;  // rad/s
  double pd_kp = 0.012;               // rad/s per g
  double pd_kd = 0.03;                // rad/s per g/s
  double flow_max_gps = 40.0;         // flow reference cap, g/s
  double flow_approach_s = 1.5;       // reference = remaining / approach time
  double flow_gain = 0.02;            // rad/s per g/s of flow error
  double flow_lag_s = 0.45;           // fall delay + filter group delay
};

class PourController {
 public:
  virtual ~PourController() = default;
  virtual void reset() = 0;
  virtual PourCommand act(const PourObservation& obs, double dt) = 0;
  // Whether PourEnv's stop rule (tilt back once weight >= target - tolerance) applies.
  virtual bool uses_stop_rule() const { return true; }
  virtual std::string name() const = 0;
};

// name: policy | open_loop | regulator | pd | flow; `policy` needs the policy file.
Result<std::unique_ptr<PourController>> make_controller(const std::string& name,
                                                        const BaselineParams& params,
                                                        const PolicyFile* policy = nullptr);

// Open-loop geometry: the tilt at which a cylinder (diameter, depth) keeps `keep_m3` below its
// rim (bisection on the capacity; 0 if it holds it upright, max_tilt if it never does).
double tilt_keeping_volume(double diameter, double depth, double keep_m3, double max_tilt);

}  // namespace sai::host::pour
