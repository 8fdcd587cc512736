#include "sim/train/train_config.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "host/pour/mlp_policy.hpp"
#include "shared/config/yaml_util.hpp"

namespace sai::sim::train {
namespace {

using config::Node;

template <typename T>
std::unexpected<Error> out_of_range(const std::string& where, const std::string& field, T v,
                                    const std::string& valid) {
  std::ostringstream o;
  o << where << ": " << field << ": must be " << valid << ", got " << v;
  return make_error(ErrorCode::kInvalidArgument, o.str());
}

Result<std::vector<std::string>> strings(const Node& n) {
  if (!n.is_sequence() || n.size() == 0) {
    return std::unexpected(n.error(ErrorCode::kInvalidArgument, "expected a non-empty list"));
  }
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    auto e = n.at(i);
    if (!e) return std::unexpected(e.error());
    auto s = e->as_string();
    if (!s) return std::unexpected(s.error());
    out.push_back(*s);
  }
  return out;
}

}  // namespace

Result<TrainConfig> TrainConfig::load(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    return make_error(ErrorCode::kNotFound, file.string() +
                                                ": cannot open the training config (see "
                                                "config/train/pournet.yaml)");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), file.string());
}

Result<TrainConfig> TrainConfig::parse(const std::string& yaml, const std::string& where) {
  auto root = Node::load_string(yaml, where);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"seed",
                                 "steps",
                                 "envs",
                                 "rollout_steps",
                                 "epochs",
                                 "minibatches",
                                 "gamma",
                                 "lambda",
                                 "clip",
                                 "value_clip",
                                 "value_coef",
                                 "entropy_coef",
                                 "max_grad_norm",
                                 "learning_rate",
                                 "hidden",
                                 "activation",
                                 "init_log_std",
                                 "icm",
                                 "env",
                                 "targets_g",
                                 "curriculum",
                                 "containers",
                                 "container_scale",
                                 "receiver",
                                 "rom",
                                 "checkpoint_every",
                                 "features"});
  if (!keys) return std::unexpected(keys.error());
  TrainConfig c;
  c.text = yaml;
  auto dbl = [&](const Node& n, const char* key, double& out) -> Result<void> {
    auto v = n.get_double(key, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  auto integer = [&](const Node& n, const char* key, int& out) -> Result<void> {
    auto v = n.get_int(key, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  double seed = static_cast<double>(c.seed), steps = static_cast<double>(c.steps);
  for (auto r :
       {dbl(*root, "seed", seed), dbl(*root, "steps", steps), integer(*root, "envs", c.envs),
        integer(*root, "rollout_steps", c.rollout_steps), integer(*root, "epochs", c.epochs),
        integer(*root, "minibatches", c.minibatches), dbl(*root, "gamma", c.gamma),
        dbl(*root, "lambda", c.lambda), dbl(*root, "clip", c.clip),
        dbl(*root, "value_clip", c.value_clip), dbl(*root, "value_coef", c.value_coef),
        dbl(*root, "entropy_coef", c.entropy_coef), dbl(*root, "max_grad_norm", c.max_grad_norm),
        dbl(*root, "learning_rate", c.learning_rate), dbl(*root, "init_log_std", c.init_log_std),
        dbl(*root, "container_scale", c.container_scale),
        integer(*root, "checkpoint_every", c.checkpoint_every)}) {
    if (!r) return std::unexpected(r.error());
  }
  if (!(seed >= 0 && seed < 9e15 && seed == std::floor(seed))) {
    return out_of_range(where, "seed", seed, "an integer >= 0");
  }
  if (!(steps >= 1 && steps <= 1e11)) return out_of_range(where, "steps", steps, "in [1, 1e11]");
  c.seed = static_cast<std::uint64_t>(seed);
  c.steps = static_cast<long long>(steps);
  auto act = root->get_string("activation", c.activation);
  if (!act) return std::unexpected(act.error());
  c.activation = *act;
  auto str = [&](const char* key, std::string& out) -> Result<void> {
    auto v = root->get_string(key, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  for (auto r : {str("receiver", c.receiver), str("rom", c.rom)}) {
    if (!r) return std::unexpected(r.error());
  }
  if (root->has("hidden")) {
    auto h = root->child("hidden");
    if (!h) return std::unexpected(h.error());
    auto v = h->as_doubles();
    if (!v) return std::unexpected(v.error());
    c.hidden.clear();
    for (double x : *v) {
      if (!(x >= 1 && x <= 1024 && x == std::floor(x))) {
        return out_of_range(where, "hidden", x, "integers in [1, 1024]");
      }
      c.hidden.push_back(static_cast<int>(x));
    }
  }
  if (root->has("features")) {
    auto n = root->child("features");
    if (!n) return std::unexpected(n.error());
    auto v = strings(*n);
    if (!v) return std::unexpected(v.error());
    c.features = *v;
  }
  if (root->has("targets_g")) {
    auto t = root->child("targets_g");
    if (!t) return std::unexpected(t.error());
    auto v = t->as_doubles();
    if (!v) return std::unexpected(v.error());
    if (v->size() != 2)
      return out_of_range(where, "targets_g", v->size(), "[min, max] (2 numbers)");
    c.target_min_g = (*v)[0];
    c.target_max_g = (*v)[1];
  }
  if (root->has("containers")) {
    auto n = root->child("containers");
    if (!n) return std::unexpected(n.error());
    auto v = strings(*n);
    if (!v) return std::unexpected(v.error());
    c.containers = *v;
  }
  if (root->has("icm")) {
    auto n = root->child("icm");
    if (!n) return std::unexpected(n.error());
    auto k = n->expect_keys({"enabled", "feature_dim", "hidden", "beta", "eta", "learning_rate"});
    if (!k) return std::unexpected(k.error());
    auto en = n->get_bool("enabled", c.icm.enabled);
    if (!en) return std::unexpected(en.error());
    c.icm.enabled = *en;
    for (auto r : {integer(*n, "feature_dim", c.icm.feature_dim),
                   integer(*n, "hidden", c.icm.hidden), dbl(*n, "beta", c.icm.beta),
                   dbl(*n, "eta", c.icm.eta), dbl(*n, "learning_rate", c.icm.learning_rate)}) {
      if (!r) return std::unexpected(r.error());
    }
  }
  if (root->has("env")) {
    auto n = root->child("env");
    if (!n) return std::unexpected(n.error());
    auto k = n->expect_keys({"control_period_s", "max_steps", "tolerance_g", "fill_ml",
                             "max_rotation_speed", "max_translation_speed", "error_penalty_per_g",
                             "spill_penalty_per_g"});
    if (!k) return std::unexpected(k.error());
    for (auto r : {dbl(*n, "control_period_s", c.env.control_period_s),
                   integer(*n, "max_steps", c.env.max_steps),
                   dbl(*n, "tolerance_g", c.env.tolerance_g), dbl(*n, "fill_ml", c.env.fill_ml),
                   dbl(*n, "max_rotation_speed", c.env.max_rotation_speed),
                   dbl(*n, "max_translation_speed", c.env.max_translation_speed),
                   dbl(*n, "error_penalty_per_g", c.env.error_penalty_per_g),
                   dbl(*n, "spill_penalty_per_g", c.env.spill_penalty_per_g)}) {
      if (!r) return std::unexpected(r.error());
    }
  }
  if (root->has("curriculum")) {
    auto n = root->child("curriculum");
    if (!n) return std::unexpected(n.error());
    if (!n->is_sequence() || n->size() == 0) {
      return std::unexpected(n->error(ErrorCode::kInvalidArgument, "expected a list of lessons"));
    }
    for (std::size_t i = 0; i < n->size(); ++i) {
      auto l = n->at(i);
      if (!l) return std::unexpected(l.error());
      auto k = l->expect_keys({"fraction", "liquids", "randomization"});
      if (!k) return std::unexpected(k.error());
      Lesson lesson;
      auto f = l->required_double("fraction");
      if (!f) return std::unexpected(f.error());
      lesson.fraction = *f;
      auto rz = l->get_double("randomization", 0.0);
      if (!rz) return std::unexpected(rz.error());
      lesson.randomization = *rz;
      auto lq = l->child("liquids");
      if (!lq) return std::unexpected(lq.error());
      auto names = strings(*lq);
      if (!names) return std::unexpected(names.error());
      lesson.liquids = *names;
      c.curriculum.push_back(lesson);
    }
  } else {
    c.curriculum.push_back({1.0, {"water"}, 0.0});
  }
  auto v = c.validate(where);
  if (!v) return std::unexpected(v.error());
  return c;
}

Result<void> TrainConfig::validate(const std::string& where) const {
  if (envs < 1 || envs > 4096) return out_of_range(where, "envs", envs, "in [1, 4096]");
  if (rollout_steps < 2 || rollout_steps > 100000) {
    return out_of_range(where, "rollout_steps", rollout_steps, "in [2, 100000]");
  }
  if (epochs < 1 || epochs > 100) return out_of_range(where, "epochs", epochs, "in [1, 100]");
  if (minibatches < 1 || minibatches > envs * rollout_steps) {
    return out_of_range(where, "minibatches", minibatches, "in [1, envs * rollout_steps]");
  }
  const std::pair<const char*, double> unit[] = {{"gamma", gamma}, {"lambda", lambda}};
  for (const auto& [name, x] : unit) {
    if (!(x >= 0.0 && x <= 1.0)) return out_of_range(where, name, x, "in [0, 1]");
  }
  const std::pair<const char*, double> pos[] = {{"clip", clip},
                                                {"value_clip", value_clip},
                                                {"value_coef", value_coef},
                                                {"max_grad_norm", max_grad_norm},
                                                {"learning_rate", learning_rate}};
  for (const auto& [name, x] : pos) {
    if (!(x > 0.0 && x <= 10.0)) return out_of_range(where, name, x, "in (0, 10]");
  }
  if (!(entropy_coef >= 0.0 && entropy_coef <= 1.0)) {
    return out_of_range(where, "entropy_coef", entropy_coef, "in [0, 1]");
  }
  if (activation != "tanh" && activation != "relu") {
    return out_of_range(where, "activation", activation, "tanh or relu");
  }
  if (hidden.empty()) return out_of_range(where, "hidden", 0, "a non-empty list of layer widths");
  for (std::size_t i = 0; i < features.size(); ++i) {
    std::string known;
    for (const char* n : host::pour::kFeatureNames)
      known += (known.empty() ? "" : ", ") + std::string(n);
    if (host::pour::feature_index(features[i]) < 0) {
      return make_error(ErrorCode::kInvalidArgument, where + ": features[" + std::to_string(i) +
                                                         "]: unknown feature '" + features[i] +
                                                         "' (" + known + ")");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (features[j] == features[i]) {
        return make_error(ErrorCode::kInvalidArgument, where + ": features[" + std::to_string(i) +
                                                           "]: '" + features[i] + "' twice");
      }
    }
  }
  if (!(init_log_std >= -5.0 && init_log_std <= 1.0)) {
    return out_of_range(where, "init_log_std", init_log_std, "in [-5, 1]");
  }
  if (icm.feature_dim < 1 || icm.feature_dim > 512 || icm.hidden < 1 || icm.hidden > 1024) {
    return out_of_range(where, "icm.feature_dim/hidden", icm.feature_dim,
                        "in [1, 512] / [1, 1024]");
  }
  if (!(icm.beta >= 0.0 && icm.beta <= 1.0))
    return out_of_range(where, "icm.beta", icm.beta, "in [0, 1]");
  if (!(icm.eta >= 0.0 && icm.eta <= 10.0))
    return out_of_range(where, "icm.eta", icm.eta, "in [0, 10]");
  if (!(icm.learning_rate > 0.0 && icm.learning_rate <= 1.0)) {
    return out_of_range(where, "icm.learning_rate", icm.learning_rate, "in (0, 1]");
  }
  if (!(env.control_period_s >= 0.01 && env.control_period_s <= 1.0)) {
    return out_of_range(where, "env.control_period_s", env.control_period_s, "in [0.01, 1]");
  }
  if (env.max_steps < 10 || env.max_steps > 100000) {
    return out_of_range(where, "env.max_steps", env.max_steps, "in [10, 100000]");
  }
  if (!(env.tolerance_g >= 0.0 && env.tolerance_g <= 100.0)) {
    return out_of_range(where, "env.tolerance_g", env.tolerance_g, "in [0, 100]");
  }
  if (!(env.fill_ml > 0.0 && env.fill_ml <= 5000.0)) {
    return out_of_range(where, "env.fill_ml", env.fill_ml, "in (0, 5000]");
  }
  if (!(env.max_rotation_speed > 0.0 && env.max_rotation_speed <= 10.0) ||
      !(env.max_translation_speed > 0.0 && env.max_translation_speed <= 2.0)) {
    return out_of_range(where, "env.max_rotation_speed/max_translation_speed",
                        env.max_rotation_speed, "in (0, 10] rad/s and (0, 2] m/s");
  }
  if (!(env.error_penalty_per_g >= 0.0 && env.error_penalty_per_g <= 1.0) ||
      !(env.spill_penalty_per_g >= 0.0 && env.spill_penalty_per_g <= 1.0)) {
    return out_of_range(where, "env.error_penalty_per_g/spill_penalty_per_g",
                        env.error_penalty_per_g, "in [0, 1] per g");
  }
  if (!(target_min_g > 0.0 && target_max_g >= target_min_g && target_max_g < 1e4)) {
    return out_of_range(where, "targets_g", target_min_g, "0 < min <= max < 1e4");
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < curriculum.size(); ++i) {
    const Lesson& l = curriculum[i];
    const std::string f = "curriculum[" + std::to_string(i) + "]";
    if (!(l.fraction > 0.0 && l.fraction <= 1.0)) {
      return out_of_range(where, f + ".fraction", l.fraction, "in (0, 1]");
    }
    if (!(l.randomization >= 0.0 && l.randomization < 1.0)) {
      return out_of_range(where, f + ".randomization", l.randomization, "in [0, 1)");
    }
    sum += l.fraction;
  }
  if (std::abs(sum - 1.0) > 1e-6) {
    return out_of_range(where, "curriculum fractions (sum)", sum, "1");
  }
  if (!(container_scale >= 0.0 && container_scale < 0.5)) {
    return out_of_range(where, "container_scale", container_scale, "in [0, 0.5)");
  }
  if (checkpoint_every < 1)
    return out_of_range(where, "checkpoint_every", checkpoint_every, ">= 1");
  return {};
}

int TrainConfig::lesson_at(double progress) const {
  double acc = 0.0;
  for (std::size_t i = 0; i < curriculum.size(); ++i) {
    acc += curriculum[i].fraction;
    if (progress < acc - 1e-12) return static_cast<int>(i);
  }
  return static_cast<int>(curriculum.size()) - 1;
}

}  // namespace sai::sim::train
