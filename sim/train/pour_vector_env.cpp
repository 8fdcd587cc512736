#include "sim/train/pour_vector_env.hpp"

#include <algorithm>
#include <sstream>

namespace sai::sim::train {

pour::EnvConfig make_env_config(const TrainConfig& c, double randomization,
                                const pour::PlantFactory& plant) {
  pour::EnvConfig e;
  e.control_period_s = c.env.control_period_s;
  e.max_steps = c.env.max_steps;
  e.tolerance_g = c.env.tolerance_g;
  e.max_rotation_speed = c.env.max_rotation_speed;
  e.max_translation_speed = c.env.max_translation_speed;
  e.scene.fill_ml = c.env.fill_ml;
  e.error_penalty_per_g = c.env.error_penalty_per_g;
  e.spill_penalty_per_g = c.env.spill_penalty_per_g;
  e.randomization = {randomization, randomization, randomization,
                     randomization, randomization, 0.5 * randomization};
  e.plant = plant;
  return e;
}

Result<std::unique_ptr<PourVectorEnv>> PourVectorEnv::create(
    const TrainConfig& config, const std::filesystem::path& config_dir, const pour::RomTable& rom,
    int rank) {
  std::unique_ptr<PourVectorEnv> v(new PourVectorEnv(config));
  for (const Lesson& l : config.curriculum) {
    std::vector<int> idx;
    for (const std::string& name : l.liquids) {
      auto it = std::find_if(v->liquids_.begin(), v->liquids_.end(),
                             [&](const liquid::LiquidProfile& p) { return p.name == name; });
      if (it == v->liquids_.end()) {
        auto lp = liquid::load_liquid_named(config_dir, name);
        if (!lp) return std::unexpected(lp.error());
        if (!rom.liquids.contains(name)) {
          return make_error(ErrorCode::kNotFound,
                            "training liquid '" + name + "' has no ROM coefficients in " +
                                config.rom + ": run `sai-train calibrate --liquid " + name + "`");
        }
        v->liquids_.push_back(*lp);
        it = v->liquids_.end() - 1;
      }
      idx.push_back(static_cast<int>(it - v->liquids_.begin()));
    }
    v->lesson_liquids_.push_back(idx);
  }
  for (const std::string& name : config.containers) {
    auto c = liquid::load_container_named(config_dir, name);
    if (!c) return std::unexpected(c.error());
    v->containers_.push_back(*c);
  }
  auto r = liquid::load_container_named(config_dir, config.receiver);
  if (!r) return std::unexpected(r.error());
  v->receiver_ = *r;
  for (int i = 0; i < config.envs; ++i) {
    std::seed_seq sq{config.seed,
                     static_cast<std::uint64_t>(rank) * static_cast<std::uint64_t>(config.envs) +
                         static_cast<std::uint64_t>(i),
                     std::uint64_t{0xE4F}};
    v->rngs_.emplace_back(sq);
  }
  const pour::PlantFactory plant = pour::rom_plant(rom);
  for (int i = 0; i < config.envs; ++i) {
    v->envs_.push_back(std::make_unique<pour::PourEnv>(make_env_config(config, 0.0, plant)));
  }
  v->slots_.resize(static_cast<std::size_t>(config.envs));
  for (std::size_t i = 0; i < v->slots_.size(); ++i) {
    auto s = v->start(i, v->draw_spec(i));
    if (!s) return std::unexpected(s.error());
  }
  return v;
}

EpisodeSpec PourVectorEnv::draw_spec(std::size_t i) {
  std::mt19937_64& rng = rngs_[i];
  EpisodeSpec s;
  s.lesson = lesson_;
  const auto& ls = lesson_liquids_[static_cast<std::size_t>(lesson_)];
  s.liquid = ls[std::uniform_int_distribution<std::size_t>(0, ls.size() - 1)(rng)];
  s.container =
      static_cast<int>(std::uniform_int_distribution<std::size_t>(0, containers_.size() - 1)(rng));
  const double k = config_.container_scale;
  std::uniform_real_distribution<double> f(1.0 - k, 1.0 + k);
  const auto& c = containers_[static_cast<std::size_t>(s.container)];
  s.diameter = c.inner_diameter * f(rng);
  s.depth = c.depth * f(rng);
  s.target_g =
      std::uniform_real_distribution<double>(config_.target_min_g, config_.target_max_g)(rng);
  s.seed = rng();
  return s;
}

Result<void> PourVectorEnv::start(std::size_t i, const EpisodeSpec& spec) {
  Slot& slot = slots_[i];
  slot.spec = spec;
  slot.actions.clear();
  slot.ret = 0.0;
  slot.length = 0;
  pour::PourEnv& env = *envs_[i];
  const double rz = config_.curriculum[static_cast<std::size_t>(spec.lesson)].randomization;
  env.config().randomization = {rz, rz, rz, rz, rz, 0.5 * rz};
  liquid::ContainerSpec src = containers_[static_cast<std::size_t>(spec.container)];
  src.inner_diameter = spec.diameter;
  if (src.neck_diameter > 0.0) src.neck_diameter = std::min(src.neck_diameter, 0.9 * spec.diameter);
  src.depth = spec.depth;
  auto o = env.reset(liquids_[static_cast<std::size_t>(spec.liquid)], src, receiver_, spec.target_g,
                     spec.seed);
  if (!o) return std::unexpected(o.error());
  slot.features = host::pour::PolicyFeatures(config_.features);
  set_obs(slot, *o);
  return {};
}

void PourVectorEnv::set_obs(Slot& slot, const pour::Observation& obs) const {
  slot.obs = obs;
  host::pour::PourObservation h{};
  for (std::size_t k = 0; k < h.size(); ++k) h[k] = obs[k];
  slot.features.update(h, config_.env.control_period_s, slot.feat.data());
}

void PourVectorEnv::write_obs(const Slot& slot, float* out) const {
  for (std::size_t k = 0; k < 12; ++k) out[k] = static_cast<float>(slot.obs[k]);
  for (int k = 0; k < obs_dim_ - 12; ++k)
    out[12 + k] = static_cast<float>(slot.feat[static_cast<std::size_t>(k)]);
}

void PourVectorEnv::observe(std::vector<float>& obs) const {
  const auto d = static_cast<std::size_t>(obs_dim_);
  obs.resize(slots_.size() * d);
  for (std::size_t i = 0; i < slots_.size(); ++i) write_obs(slots_[i], obs.data() + i * d);
}

void PourVectorEnv::step(const std::vector<float>& actions, StepBatch& out) {
  const std::size_t n = slots_.size();
  out.rewards.assign(n, 0.0f);
  out.dones.assign(n, 0);
  const auto d = static_cast<std::size_t>(obs_dim_);
  out.terminal_obs.resize(n * d);
  out.ended.clear();
  for (std::size_t i = 0; i < n; ++i) {
    Slot& slot = slots_[i];
    const float a0 = std::clamp(actions[2 * i], -1.0f, 1.0f);
    const float a1 = std::clamp(actions[2 * i + 1], -1.0f, 1.0f);
    slot.actions.push_back(a0);
    slot.actions.push_back(a1);
    const pour::StepResult r = envs_[i]->step(
        {a0 * config_.env.max_rotation_speed, a1 * config_.env.max_translation_speed});
    slot.ret += r.reward;
    ++slot.length;
    set_obs(slot, r.observation);
    out.rewards[i] = static_cast<float>(r.reward);
    write_obs(slot, out.terminal_obs.data() + i * d);
    if (r.done) {
      out.dones[i] = 1;
      out.ended.push_back({static_cast<int>(i), slot.spec.lesson, slot.ret, slot.length,
                           std::abs(r.info.measured_g - slot.spec.target_g), r.info.spilled_g});
      // A reset cannot fail here: the same liquids and containers were validated in create().
      (void)start(i, draw_spec(i));
    }
  }
}

std::string PourVectorEnv::save_state() const {
  std::ostringstream o;
  o.precision(17);
  o << "pourvec2 " << slots_.size() << ' ' << lesson_ << '\n';
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    o << rngs_[i] << '\n';
    const Slot& s = slots_[i];
    const EpisodeSpec& p = s.spec;
    o << p.lesson << ' ' << p.liquid << ' ' << p.container << ' ' << p.diameter << ' ' << p.depth
      << ' ' << p.target_g << ' ' << p.seed << ' ';
    const auto& h = envs_[i]->error_history();
    o << h.size();
    for (double e : h) o << ' ' << e;
    o << ' ' << s.actions.size();
    for (float a : s.actions) o << ' ' << a;
    o << '\n';
  }
  return o.str();
}

Result<void> PourVectorEnv::load_state(const std::string& state) {
  std::istringstream in(state);
  std::string magic;
  std::size_t n = 0;
  int lesson = 0;
  in >> magic >> n >> lesson;
  if (magic != "pourvec2" || n != slots_.size()) {
    return make_error(ErrorCode::kParse, "checkpoint: environment state is for " +
                                             std::to_string(n) + " envs, this run has " +
                                             std::to_string(slots_.size()) +
                                             " (resume with the same --envs)");
  }
  lesson_ = lesson;
  for (std::size_t i = 0; i < n; ++i) {
    in >> rngs_[i];
    EpisodeSpec p;
    std::size_t nh = 0, na = 0;
    in >> p.lesson >> p.liquid >> p.container >> p.diameter >> p.depth >> p.target_g >> p.seed >>
        nh;
    std::deque<double> hist(nh);
    for (double& e : hist) in >> e;
    in >> na;
    std::vector<float> acts(na);
    for (float& a : acts) in >> a;
    if (!in || p.liquid < 0 || p.liquid >= static_cast<int>(liquids_.size()) || p.container < 0 ||
        p.container >= static_cast<int>(containers_.size()) || p.lesson < 0 ||
        p.lesson >= static_cast<int>(config_.curriculum.size())) {
      return make_error(ErrorCode::kParse, "checkpoint: environment " + std::to_string(i) +
                                               ": malformed or for another config");
    }
    envs_[i]->set_error_history(std::move(hist));
    auto s = start(i, p);
    if (!s) return s;
    Slot& slot = slots_[i];
    for (std::size_t k = 0; k + 1 < acts.size(); k += 2) {
      const pour::StepResult r = envs_[i]->step({acts[k] * config_.env.max_rotation_speed,
                                                 acts[k + 1] * config_.env.max_translation_speed});
      slot.ret += r.reward;
      ++slot.length;
      set_obs(slot, r.observation);
    }
    slot.actions = std::move(acts);
  }
  return {};
}

}  // namespace sai::sim::train
