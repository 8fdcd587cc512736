#include "sim/pour/pour_env.hpp"

#include <algorithm>
#include <cmath>

#include "host/pour/action_handler.hpp"

namespace sai::sim::pour {
namespace {

class ScenePlant final : public PourPlant {
 public:
  explicit ScenePlant(std::unique_ptr<PourScene> s) : s_(std::move(s)) {}
  void advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad) override {
    s_->advance(duration, pivot, tilt_rad);
  }
  double measured_receiver_g() const override { return s_->measured_receiver_g(); }
  double tilt() const override { return s_->tilt(); }
  Eigen::Vector3d pivot() const override { return s_->pivot(); }
  bool containers_collide() const override { return s_->containers_collide(); }
  PlantMasses masses() const override {
    const MassCounts m = s_->counts();
    return {s_->grams(m.source), s_->grams(m.receiver), s_->grams(m.spilled)};
  }
  double initial_g() const override { return s_->grams(s_->initial_particles()); }
  double time() const override { return s_->time(); }
  const SceneConfig& config() const override { return s_->config(); }
  const PourScene& scene() const { return *s_; }

 private:
  std::unique_ptr<PourScene> s_;
};

}  // namespace

PlantFactory rrs_pl_plant() {
  return [](const SceneConfig& sc,
            const liquid::LiquidProfile& lp) -> Result<std::unique_ptr<PourPlant>> {
    auto s = PourScene::create(sc, lp);
    if (!s) return std::unexpected(s.error());
    return std::unique_ptr<PourPlant>(std::make_unique<ScenePlant>(std::move(*s)));
  };
}

Result<Observation> PourEnv::reset(const liquid::LiquidProfile& profile,
                                   const liquid::ContainerSpec& source,
                                   const liquid::ContainerSpec& receiver, double target_g,
                                   std::uint64_t seed) {
  if (!(target_g > 0.0 && target_g < 1e4)) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "PourEnv::reset: target_g must be in (0, 1e4) g, got " + std::to_string(target_g));
  }
  std::mt19937_64 rng(seed);
  auto factor = [&rng](double x) {
    if (x <= 0.0) return 1.0;
    return std::uniform_real_distribution<double>(1.0 - x, 1.0 + x)(rng);
  };
  const Randomization& rz = config_.randomization;
  liquid_ = profile;
  liquid_.density *= factor(rz.density);
  const double fv = factor(rz.viscosity);
  liquid_.xsph_viscosity = std::min(1.0, liquid_.xsph_viscosity * fv);
  liquid_.flex.viscosity *= fv;
  const double fc = factor(rz.cohesion);
  liquid_.cohesion = std::min(5.0, liquid_.cohesion * fc);
  liquid_.flex.cohesion *= fc;
  const double fa = factor(rz.adhesion);
  liquid_.adhesion = std::min(5.0, liquid_.adhesion * fa);
  liquid_.flex.adhesion *= fa;
  const double fs = factor(rz.surface_tension);
  liquid_.surface_tension = std::min(0.2, liquid_.surface_tension * fs);
  liquid_.flex.surface_tension *= fs;
  if (config_.hook) config_.hook(liquid_, rng);
  SceneConfig sc = config_.scene;
  sc.solver.rest_distance *= factor(rz.rest_distance);
  sc.source = source;
  sc.receiver = receiver;
  sc.seed = seed;
  // The scene is built with the source at the pour position, then moved to the start.
  plant_.reset();
  scene_ = nullptr;
  auto s = config_.plant ? config_.plant(sc, liquid_) : rrs_pl_plant()(sc, liquid_);
  if (!s) return std::unexpected(s.error());
  plant_ = std::move(*s);
  if (const auto* sp = dynamic_cast<const ScenePlant*>(plant_.get())) scene_ = &sp->scene();
  target_g_ = target_g;
  step_ = 0;
  done_ = false;
  filled_ = false;
  max_tilt_seen_ = 0.0;
  episode_reward_ = 0.0;
  // Start beside the receiver (Algorithm 4 then translates it): move there quickly but
  // smoothly before the episode begins (0.5 s, not counted as steps).
  const Eigen::Vector3d start = pour_position() + config_.start_offset;
  plant_->advance(0.5, start, 0.0);
  return observe();
}

Eigen::Vector3d PourEnv::pour_position() const {
  const SceneConfig& c = plant_->config();
  return host::pour::pour_position(c.receiver_position, c.source.inner_diameter, c.source.depth,
                                   c.grasp_height, c.pivot.z());
}

double PourEnv::average_error_g() const {
  if (errors_.empty()) return 0.0;
  double s = 0.0;
  for (double e : errors_) s += e;
  return s / static_cast<double>(errors_.size());
}

Observation PourEnv::observe() const {
  Observation o{};
  o[0] = liquid_.density / 1000.0;
  o[1] = liquid_.flex.cohesion;
  o[2] = liquid_.flex.surface_tension;
  o[3] = liquid_.flex.viscosity;
  o[4] = liquid_.flex.adhesion;
  o[5] = plant_->config().source.inner_diameter;
  o[6] = plant_->config().source.depth;
  o[7] = plant_->measured_receiver_g();
  o[8] = target_g_;
  o[9] = target_g_ - o[7];
  o[10] = average_error_g();
  o[11] = plant_->tilt();
  return o;
}

StepResult PourEnv::step(const Action& action) {
  StepResult r;
  if (!plant_ || done_) {
    r.done = true;
    if (plant_) r.observation = observe();
    return r;
  }
  const double dt = config_.control_period_s;
  // Algorithm 4: the action handler (host/pour/action_handler.hpp, shared with sai-host's task).
  const SceneConfig& c = plant_->config();
  host::pour::HandlerGeometry g;
  g.pour_position = pour_position();
  g.receiver_inner_radius = 0.5 * c.receiver.inner_diameter;
  g.receiver_top_z = c.receiver_position.z() + c.receiver.bottom_thickness + c.receiver.depth;
  g.source_clearance = (c.source.depth - c.grasp_height) + c.source.bottom_thickness;
  host::pour::HandlerLimits l;
  l.tolerance_g = config_.tolerance_g;
  l.max_rotation_speed = config_.max_rotation_speed;
  l.max_translation_speed = config_.max_translation_speed;
  l.max_tilt_rad = config_.max_tilt_rad;
  l.stop_rule = config_.stop_rule;
  host::pour::HandlerState hs;
  hs.pivot = plant_->pivot();
  hs.tilt = plant_->tilt();
  hs.filled = filled_;
  hs = host::pour::apply_action(g, l, hs, {action.rotation_speed, action.translation_speed},
                                plant_->measured_receiver_g(), target_g_, dt);
  filled_ = hs.filled;
  plant_->advance(dt, hs.pivot, hs.tilt);
  ++step_;
  max_tilt_seen_ = std::max(max_tilt_seen_, plant_->tilt());
  if (!config_.stop_rule && max_tilt_seen_ > 0.2 && plant_->tilt() <= 1e-6) filled_ = true;
  // Algorithm 5: extrinsic reward.
  double measured = plant_->measured_receiver_g();
  if (!filled_ && measured < target_g_ - config_.tolerance_g) r.reward -= 1.0 / config_.max_steps;
  r.info.collision = plant_->containers_collide();
  bool done = false;
  if (r.info.collision) {
    r.reward -= 1.0;
    done = true;
  } else if ((filled_ && plant_->tilt() <= 1e-6) || step_ >= config_.max_steps) {
    done = true;
    if (config_.settle_s > 0.0) {
      const double back = plant_->tilt() / config_.max_rotation_speed;
      if (back > 0.0) plant_->advance(back, plant_->pivot(), 0.0);
      plant_->advance(config_.settle_s, plant_->pivot(), 0.0);
      measured = plant_->measured_receiver_g();
    }
    const double err = std::abs(measured - target_g_);
    r.info.error_g = err;
    if (err <= 10.0) {
      r.reward += 1.0;
      errors_.push_back(err);
      while (static_cast<int>(errors_.size()) > config_.history_episodes) errors_.pop_front();
    }
    if (!errors_.empty() && average_error_g() <= 20.0) r.reward += 1.0;
    r.reward -= config_.error_penalty_per_g * err +
                config_.spill_penalty_per_g * plant_->masses().spilled_g;
  }
  done_ = done;
  episode_reward_ += r.reward;
  const PlantMasses m = plant_->masses();
  r.info.poured_g = m.receiver_g;
  r.info.spilled_g = m.spilled_g;
  r.info.remaining_g = m.source_g;
  r.info.measured_g = measured;
  r.info.step = step_;
  r.done = done;
  r.observation = observe();
  return r;
}

}  // namespace sai::sim::pour
