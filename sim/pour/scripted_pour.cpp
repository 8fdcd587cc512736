#include "sim/pour/scripted_pour.hpp"

#include <chrono>
#include <cmath>

namespace sai::sim::pour {

PourResult run_scripted_pour(PourScene& scene, const TiltProfile& profile, double control_period_s,
                             const std::function<void(const PourScene&)>& on_frame,
                             double frame_every_s) {
  const auto t0 = std::chrono::steady_clock::now();
  const int steps = static_cast<int>(std::lround(profile.duration_s / control_period_s));
  double next_frame = 0.0;
  if (on_frame) {
    on_frame(scene);
    next_frame += frame_every_s;
  }
  const double start = scene.time();
  for (int k = 1; k <= steps; ++k) {
    const double t = k * control_period_s;
    scene.advance(control_period_s, scene.pivot(), profile.angle_at(t));
    if (on_frame && scene.time() - start + 1e-9 >= next_frame) {
      on_frame(scene);
      next_frame += frame_every_s;
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  PourResult r;
  const MassCounts c = scene.counts();
  r.initial_particles = scene.initial_particles();
  r.poured_particles = c.receiver;
  r.spilled_particles = c.spilled;
  r.remaining_particles = c.source;
  r.initial_g = scene.grams(r.initial_particles);
  r.poured_g = scene.grams(c.receiver);
  r.spilled_g = scene.grams(c.spilled);
  r.remaining_g = scene.grams(c.source);
  r.measured_g = scene.measured_receiver_g();
  r.sim_s = scene.time() - start;
  r.wall_s = std::chrono::duration<double>(t1 - t0).count();
  return r;
}

}  // namespace sai::sim::pour
