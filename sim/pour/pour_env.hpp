// PourEnv: the learning environment of PourNet (dissertation ch. 6) on top of PourScene.
//
//  reset(profile, source, receiver, target_g, seed) -> observation
//  step(action) -> {observation, reward, done, info}
//
// Observation (12-D, §6.5.7), in this order:
//   [0..4]  liquid features: density (g/ml), cohesion, surface tension, viscosity, adhesion
//           (the profile's FleX values, Tables 3.5 / 6.2, after domain randomisation)
//   [5..6]  pouring container geometry: inner diameter, depth (m)
//   [7]     F/T feedback: filtered weight of the liquid in the receiving container (g)
//   [8]     user input: target (g)
//   [9]     fill difference: target - weight (g)
//   [10]    average pouring error over the past successful episodes (g)
//   [11]    tilt of the pouring container (rad)
// Action (2-D): rotation speed omega (rad/s) and translation speed r (m/s), turned into a 3-D
// motion of the source by the action handler of Algorithm 4: while the source is not above the
// receiver it moves (up first if it is too low, then horizontally towards the pour position at
// speed |r|); above it, it tilts by omega*dt while the weight is below target - tolerance and
// tilts back (at |omega|) once it is reached. Reward: Algorithm 5 (-1/max_steps per step while
// not filled, -1 and done on a container collision, +1 if the final error <= 10 g, +1 if the
// average error over the past n successful episodes <= 20 g). The episode ends when the target
// is reached and the source is upright again, on a collision, or after max_steps.
// The plant (EnvConfig::plant) is RRS-PL by default, or the reduced-order model (rom.hpp): the
// observation, the action handler and the reward are this class's, whatever the plant.
// Domain randomisation: `randomization` scales liquid parameters by uniform factors drawn from
// the episode seed; `hook` (optional) may change the profile further before the scene is built.
#pragma once

#include <array>
#include <deque>
#include <functional>
#include <memory>
#include <random>

#include "sim/pour/pour_plant.hpp"

namespace sai::sim::pour {

using Observation = std::array<double, 12>;

struct Action {
  double rotation_speed = 0.0;     // rad/s, about the source's forward (pouring) axis
  double translation_speed = 0.0;  // m/s
};

struct StepInfo {
  double poured_g = 0, spilled_g = 0, remaining_g = 0, measured_g = 0;
  bool collision = false;
  double error_g = 0;  // |measured - target| at the end of the episode, after settling
  int step = 0;
};

struct StepResult {
  Observation observation{};
  double reward = 0.0;
  bool done = false;
  StepInfo info;
};

struct Randomization {
  // Each factor is drawn uniformly from [1 - x, 1 + x] (0: off).
  double density = 0.0, viscosity = 0.0, cohesion = 0.0, adhesion = 0.0, surface_tension = 0.0;
  double rest_distance = 0.0;
};

struct EnvConfig {
  SceneConfig scene;               // solver, geometry defaults, sensor
  double control_period_s = 0.05;  // one step()
  int max_steps = 400;
  double tolerance_g = 5.0;            // Delta L_w
  double max_rotation_speed = 1.5;     // rad/s (actions are clamped)
  double max_translation_speed = 0.2;  // m/s
  double max_tilt_rad = 2.4;
  Eigen::Vector3d start_offset{-0.12, 0.0, 0.0};  // source start relative to the pour position
  int history_episodes = 10;                      // n of Algorithm 5
  Randomization randomization;
  std::function<void(liquid::LiquidProfile&, std::mt19937_64&)> hook;
  PlantFactory plant;  // empty: RRS-PL (rrs_pl_plant())
  // false: no automatic tilt-back at target - tolerance (open-loop controllers); the episode
  // then ends once the source is upright again after having been tilted past 0.2 rad.
  bool stop_rule = true;
  // Optional shaping on top of Algorithm 5 (0: the paper's reward): at the end of an episode,
  // minus these per gram of |error| and per gram spilled.
  double error_penalty_per_g = 0.0;
  double spill_penalty_per_g = 0.0;
  // The pour's result is weighed once the liquid has settled: at the end of an episode (not a
  // collision) the source tilts upright at max_rotation_speed if it is not yet, then the plant
  // runs this long more (the liquid still in flight lands, the 1 Hz sensor filter catches up)
  // before the final weight and error are read. 0: read at once (what the scale shows while
  // liquid is still falling and the filter lags).
  double settle_s = 1.5;
};

class PourEnv {
 public:
  explicit PourEnv(EnvConfig config) : config_(std::move(config)) {}

  Result<Observation> reset(const liquid::LiquidProfile& profile,
                            const liquid::ContainerSpec& source,
                            const liquid::ContainerSpec& receiver, double target_g,
                            std::uint64_t seed);
  StepResult step(const Action& action);

  // The RRS-PL scene (nullptr when the plant is another model).
  const PourScene* scene() const { return scene_; }
  const PourPlant* plant() const { return plant_.get(); }
  const liquid::LiquidProfile& liquid() const { return liquid_; }
  double average_error_g() const;
  // Errors of the past successful episodes (Algorithm 5's history; checkpoints restore it).
  const std::deque<double>& error_history() const { return errors_; }
  void set_error_history(std::deque<double> errors) { errors_ = std::move(errors); }
  double target_g() const { return target_g_; }
  EnvConfig& config() { return config_; }

 private:
  Observation observe() const;
  // Pour position: the pivot above the receiver from which the lip's stream lands inside it.
  Eigen::Vector3d pour_position() const;

  EnvConfig config_;
  std::unique_ptr<PourPlant> plant_;
  const PourScene* scene_ = nullptr;
  liquid::LiquidProfile liquid_;
  double target_g_ = 0.0;
  int step_ = 0;
  bool done_ = true;
  bool filled_ = false;
  double max_tilt_seen_ = 0.0;
  double episode_reward_ = 0.0;
  std::deque<double> errors_;  // errors of past successful episodes
};

}  // namespace sai::sim::pour
