#include "host/skill/skill_config.hpp"

#include <cmath>

#include "shared/config/search_path.hpp"
#include "shared/config/yaml_util.hpp"

namespace sai::host::skill {

// The same values as config/skills/skill_cpd.yaml (test_hsmm checks they agree).
SkillConfig default_skill_config() {
  SkillConfig c;
  c.hsmm.states = 15;
  c.hsmm.shrinkage_count = 50.0;
  c.hsmm.shrinkage_scale = 0.005;
  c.params.rigid_cpd.w = 0.1;
  c.params.rigid_cpd.tolerance = 1e-6;
  c.params.rigid_cpd.max_iterations = 150;
  c.params.rigid_cpd.time_budget_s = 0.008;
  c.params.rigid_cpd.kernel = GaussKernel::kLowRank;
  c.params.rigid_cpd.low_rank = 40;
  c.params.nonrigid_cpd = c.params.rigid_cpd;
  return c;
}

std::filesystem::path default_skill_config_path() {
  // Not found: the bare relative name, so loading it fails naming the file.
  return config::find_config_file("skills/skill_cpd.yaml").value_or("skills/skill_cpd.yaml");
}

namespace {

#define SAI_TRY_ASSIGN(target, expr)             \
  do {                                           \
    auto _v = (expr);                            \
    if (!_v) return std::unexpected(_v.error()); \
    target = *_v;                                \
  } while (0)

Result<config::Node> section(const config::Node& root, const std::string& key) {
  if (!root.has(key)) return config::Node(YAML::Node(YAML::NodeType::Map), root.file(), key);
  return root.child(key);
}

}  // namespace

Result<SkillConfig> load_skill_config(const std::filesystem::path& file) {
  SkillConfig c = default_skill_config();
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  if (!root->is_map()) {
    return std::unexpected(root->error(ErrorCode::kParse, "expected a map of sections"));
  }
  auto keys = root->expect_keys({"hsmm", "recognition", "netmon", "arbitration", "lqt", "cpd"});
  if (!keys) return std::unexpected(keys.error());
  {
    auto s = section(*root, "hsmm");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"states", "sample_period_s", "max_iterations", "tolerance",
                             "covariance_prior", "min_duration_stddev", "shrinkage_count",
                             "shrinkage_scale", "emission_dof"});
    if (!k) return std::unexpected(k.error());
    SAI_TRY_ASSIGN(c.hsmm.states, s->get_int("states", c.hsmm.states));
    SAI_TRY_ASSIGN(c.sample_period_s, s->get_double("sample_period_s", c.sample_period_s));
    SAI_TRY_ASSIGN(c.hsmm.max_iterations, s->get_int("max_iterations", c.hsmm.max_iterations));
    SAI_TRY_ASSIGN(c.hsmm.tolerance, s->get_double("tolerance", c.hsmm.tolerance));
    SAI_TRY_ASSIGN(c.hsmm.covariance_prior,
                   s->get_double("covariance_prior", c.hsmm.covariance_prior));
    SAI_TRY_ASSIGN(c.hsmm.min_duration_stddev,
                   s->get_double("min_duration_stddev", c.hsmm.min_duration_stddev));
    SAI_TRY_ASSIGN(c.hsmm.shrinkage_count,
                   s->get_double("shrinkage_count", c.hsmm.shrinkage_count));
    SAI_TRY_ASSIGN(c.hsmm.shrinkage_scale,
                   s->get_double("shrinkage_scale", c.hsmm.shrinkage_scale));
    SAI_TRY_ASSIGN(c.hsmm.emission_dof, s->get_double("emission_dof", c.hsmm.emission_dof));
    if (!(c.hsmm.covariance_prior >= 0.0) || !(c.hsmm.shrinkage_count >= 0.0) ||
        !(c.hsmm.shrinkage_scale > 0.0) || !(c.hsmm.emission_dof >= 0.0) ||
        !(c.hsmm.min_duration_stddev > 0.0)) {
      return std::unexpected(s->error(ErrorCode::kInvalidArgument,
                                      "need covariance_prior >= 0, min_duration_stddev > 0, "
                                      "shrinkage_count >= 0, shrinkage_scale > 0, "
                                      "emission_dof >= 0"));
    }
  }
  {
    auto s = section(*root, "recognition");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"min_confidence", "template_sigma_cm", "template_band",
                             "template_velocity_s", "template_memory_s"});
    if (!k) return std::unexpected(k.error());
    RecognitionOptions& r = c.params.recognition;
    SAI_TRY_ASSIGN(r.min_confidence, s->get_double("min_confidence", r.min_confidence));
    SAI_TRY_ASSIGN(r.template_sigma, s->get_double("template_sigma_cm", r.template_sigma));
    SAI_TRY_ASSIGN(r.template_band, s->get_int("template_band", r.template_band));
    SAI_TRY_ASSIGN(r.template_velocity_s,
                   s->get_double("template_velocity_s", r.template_velocity_s));
    SAI_TRY_ASSIGN(r.template_memory_s, s->get_double("template_memory_s", r.template_memory_s));
    if (!(r.template_sigma >= 0.0) || r.template_band < 0 || r.template_band > 1000 ||
        !(r.template_velocity_s >= 0.0) || !(r.template_memory_s >= 0.0) ||
        !std::isfinite(r.template_sigma + r.template_velocity_s + r.template_memory_s)) {
      return std::unexpected(s->error(ErrorCode::kInvalidArgument,
                                      "need template_sigma_cm >= 0 (0 = off), 0 <= "
                                      "template_band <= 1000, template_velocity_s >= 0 and "
                                      "template_memory_s >= 0"));
    }
  }
  {
    auto s = section(*root, "netmon");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"deadline_ms"});
    if (!k) return std::unexpected(k.error());
    double ms = c.params.deadline_s * 1e3;
    SAI_TRY_ASSIGN(ms, s->get_double("deadline_ms", ms));
    c.params.deadline_s = ms * 1e-3;
  }
  {
    auto s = section(*root, "arbitration");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"update_period_ms", "resample_step_cm", "window_steps",
                             "rigid_error_cm", "on_skill_error_cm", "alpha_step"});
    if (!k) return std::unexpected(k.error());
    double ms = c.params.update_period_s * 1e3;
    SAI_TRY_ASSIGN(ms, s->get_double("update_period_ms", ms));
    c.params.update_period_s = ms * 1e-3;
    SAI_TRY_ASSIGN(c.params.resample_step,
                   s->get_double("resample_step_cm", c.params.resample_step));
    SAI_TRY_ASSIGN(c.params.window, s->get_int("window_steps", c.params.window));
    SAI_TRY_ASSIGN(c.params.rigid_error, s->get_double("rigid_error_cm", c.params.rigid_error));
    SAI_TRY_ASSIGN(c.params.on_skill_error,
                   s->get_double("on_skill_error_cm", c.params.on_skill_error));
    SAI_TRY_ASSIGN(c.params.alpha_step, s->get_double("alpha_step", c.params.alpha_step));
  }
  {
    auto s = section(*root, "lqt");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"control_weight"});
    if (!k) return std::unexpected(k.error());
    SAI_TRY_ASSIGN(c.params.lqt_control_weight,
                   s->get_double("control_weight", c.params.lqt_control_weight));
  }
  {
    auto s = section(*root, "cpd");
    if (!s) return std::unexpected(s.error());
    auto k = s->expect_keys({"w", "beta", "lambda", "max_iterations", "tolerance", "time_budget_ms",
                             "kernel", "low_rank", "coarse_levels", "coarse_switch", "accelerate"});
    if (!k) return std::unexpected(k.error());
    CpdOptions& o = c.params.rigid_cpd;
    SAI_TRY_ASSIGN(o.w, s->get_double("w", o.w));
    SAI_TRY_ASSIGN(o.beta, s->get_double("beta", o.beta));
    SAI_TRY_ASSIGN(o.lambda, s->get_double("lambda", o.lambda));
    SAI_TRY_ASSIGN(o.max_iterations, s->get_int("max_iterations", o.max_iterations));
    SAI_TRY_ASSIGN(o.tolerance, s->get_double("tolerance", o.tolerance));
    double ms = o.time_budget_s * 1e3;
    SAI_TRY_ASSIGN(ms, s->get_double("time_budget_ms", ms));
    o.time_budget_s = ms * 1e-3;
    std::string kernel;
    SAI_TRY_ASSIGN(kernel, s->get_string("kernel", "direct"));
    if (kernel == "direct") {
      o.kernel = GaussKernel::kDirect;
    } else if (kernel == "low_rank") {
      o.kernel = GaussKernel::kLowRank;
    } else {
      return std::unexpected(
          s->error(ErrorCode::kInvalidArgument,
                   "kernel: expected 'direct' or 'low_rank', got '" + kernel + "'"));
    }
    SAI_TRY_ASSIGN(o.low_rank, s->get_int("low_rank", o.low_rank));
    SAI_TRY_ASSIGN(o.coarse_levels, s->get_int("coarse_levels", o.coarse_levels));
    SAI_TRY_ASSIGN(o.coarse_switch, s->get_double("coarse_switch", o.coarse_switch));
    SAI_TRY_ASSIGN(o.accelerate, s->get_bool("accelerate", o.accelerate));
    if (o.coarse_levels < 0 || o.coarse_levels > 8 || !(o.coarse_switch > 0.0)) {
      return std::unexpected(s->error(ErrorCode::kInvalidArgument,
                                      "need 0 <= coarse_levels <= 8 and coarse_switch > 0"));
    }
    c.params.nonrigid_cpd = o;
  }
  if (!(c.params.recognition.min_confidence > 0.0 && c.params.recognition.min_confidence < 1.0) ||
      !(c.params.resample_step > 0.0) || !(c.sample_period_s > 0.0) || c.params.window < 0 ||
      !(c.params.alpha_step > 0.0 && c.params.alpha_step <= 1.0) || c.hsmm.states < 1 ||
      !(c.params.on_skill_error >= 0.0 && c.params.on_skill_error <= c.params.rigid_error)) {
    return std::unexpected(root->error(
        ErrorCode::kInvalidArgument,
        "need 0 < min_confidence < 1, resample_step_cm > 0, sample_period_s > 0, window_steps >= "
        "0, 0 < alpha_step <= 1, states >= 1, 0 <= on_skill_error_cm <= rigid_error_cm"));
  }
  return c;
}

}  // namespace sai::host::skill
