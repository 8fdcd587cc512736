// A scripted pour: the source follows a tilt profile (pivot fixed) for the profile's duration;
// used by `sai-sim pour` / `render` and by the tests. `on_frame` (optional) is called every
// `frame_every_s` of simulated time, e.g. to write PNG frames.
#pragma once

#include <functional>

#include "sim/pour/pour_scene.hpp"
#include "sim/pour/tilt_profile.hpp"

namespace sai::sim::pour {

struct PourResult {
  double initial_g = 0, poured_g = 0, spilled_g = 0, remaining_g = 0, measured_g = 0;
  int initial_particles = 0, poured_particles = 0, spilled_particles = 0, remaining_particles = 0;
  double sim_s = 0, wall_s = 0;
  double realtime_factor() const { return wall_s > 0 ? sim_s / wall_s : 0.0; }
};

PourResult run_scripted_pour(PourScene& scene, const TiltProfile& profile,
                             double control_period_s = 0.01,
                             const std::function<void(const PourScene&)>& on_frame = {},
                             double frame_every_s = 0.04);

}  // namespace sai::sim::pour
