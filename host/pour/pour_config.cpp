#include "host/pour/pour_config.hpp"

#include "shared/config/yaml_util.hpp"

namespace sai::host::pour {

Result<LiquidFeatures> load_liquid_features(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  LiquidFeatures l;
  auto name = root->required_string("name");
  if (!name) return std::unexpected(name.error());
  l.name = *name;
  auto d = root->get_in_range("density", 1000.0, 100.0, 20000.0);
  if (!d) return std::unexpected(d.error());
  l.density = *d;
  auto flex = root->child("flex");
  if (!flex) return std::unexpected(flex.error());
  double* fields[] = {&l.cohesion, &l.surface_tension, &l.viscosity, &l.adhesion};
  const char* names[] = {"cohesion", "surface_tension", "viscosity", "adhesion"};
  for (int i = 0; i < 4; ++i) {
    auto v = flex->get_in_range(names[i], 0.0, 0.0, 1e4);
    if (!v) return std::unexpected(v.error());
    *fields[i] = *v;
  }
  return l;
}

Result<ContainerGeometry> load_container_geometry(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  ContainerGeometry c;
  auto name = root->required_string("name");
  if (!name) return std::unexpected(name.error());
  c.name = *name;
  struct F {
    const char* key;
    double* v;
    double lo, hi;
  } fs[] = {{"inner_diameter", &c.inner_diameter, 0.005, 1.0},
            {"depth", &c.depth, 0.005, 1.0},
            {"wall_thickness", &c.wall_thickness, 0.0005, 0.05},
            {"bottom_thickness", &c.bottom_thickness, 0.0005, 0.05}};
  for (auto& f : fs) {
    auto v = root->required_double(f.key);
    if (!v) return std::unexpected(v.error());
    if (!(*v >= f.lo && *v <= f.hi)) {
      return make_error(ErrorCode::kInvalidArgument,
                        file.string() + ": " + f.key + ": " + std::to_string(*v) + " is outside [" +
                            std::to_string(f.lo) + ", " + std::to_string(f.hi) + "] m");
    }
    *f.v = *v;
  }
  auto m = root->get_in_range("mass_kg", 0.0, 0.0, 100.0);
  if (!m) return std::unexpected(m.error());
  c.mass_kg = *m;
  return c;
}

Result<PourSettings> load_pour_settings(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"control_period_s",
                                 "tolerance_g",
                                 "max_rotation_speed",
                                 "max_translation_speed",
                                 "max_tilt_rad",
                                 "max_tilt_lead_rad",
                                 "grasp_height",
                                 "grasp_offset_m",
                                 "receiver_ahead_m",
                                 "table_z",
                                 "pour_height_m",
                                 "lip_over_receiver",
                                 "onset_tilt_rate_radps",
                                 "onset_margin_rad",
                                 "reach_min_singular_value",
                                 "stop_lead_s",
                                 "flow_window_s",
                                 "reversal_decel_radps2",
                                 "pd_kp",
                                 "pd_kd",
                                 "receiver_container",
                                 "approach_tolerance_m",
                                 "approach_timeout_s",
                                 "weigh_s",
                                 "max_pour_s",
                                 "settle_s",
                                 "upright_tol_rad",
                                 "tilt_back_timeout_s",
                                 "retreat_timeout_s",
                                 "state_timeout_s",
                                 "max_target_g"});
  if (!keys) return std::unexpected(keys.error());
  PourSettings s;
  struct F {
    const char* key;
    double* v;
    double lo, hi;
  } fs[] = {{"control_period_s", &s.control_period_s, 0.005, 0.5},
            {"tolerance_g", &s.tolerance_g, 0.0, 100.0},
            {"max_rotation_speed", &s.max_rotation_speed, 0.05, 5.0},
            {"max_translation_speed", &s.max_translation_speed, 0.01, 1.0},
            {"max_tilt_rad", &s.max_tilt_rad, 0.1, 3.1},
            {"max_tilt_lead_rad", &s.max_tilt_lead_rad, 0.01, 3.0},
            {"grasp_height", &s.grasp_height, 0.0, 0.5},
            {"grasp_offset_m", &s.grasp_offset_m, 0.0, 0.5},
            {"receiver_ahead_m", &s.receiver_ahead_m, 0.0, 1.0},
            {"pour_height_m", &s.pour_height_m, 0.0, 2.0},
            {"stop_lead_s", &s.stop_lead_s, 0.0, 5.0},
            {"onset_tilt_rate_radps", &s.onset_tilt_rate_radps, 0.0, 5.0},
            {"onset_margin_rad", &s.onset_margin_rad, 0.0, 1.5},
            {"reach_min_singular_value", &s.reach_min_singular_value, 0.0, 1.0},
            {"flow_window_s", &s.flow_window_s, 0.02, 2.0},
            {"reversal_decel_radps2", &s.reversal_decel_radps2, 0.0, 100.0},
            {"pd_kp", &s.pd_kp, 0.0, 1.0},
            {"pd_kd", &s.pd_kd, 0.0, 1.0},
            {"table_z", &s.table_z, -2.0, 2.0},
            {"approach_tolerance_m", &s.approach_tolerance_m, 0.001, 0.05},
            {"approach_timeout_s", &s.approach_timeout_s, 1.0, 600.0},
            {"weigh_s", &s.weigh_s, 0.05, 10.0},
            {"max_pour_s", &s.max_pour_s, 1.0, 600.0},
            {"settle_s", &s.settle_s, 0.0, 30.0},
            {"upright_tol_rad", &s.upright_tol_rad, 0.001, 0.5},
            {"tilt_back_timeout_s", &s.tilt_back_timeout_s, 1.0, 600.0},
            {"retreat_timeout_s", &s.retreat_timeout_s, 1.0, 600.0},
            {"state_timeout_s", &s.state_timeout_s, 0.05, 10.0},
            {"max_target_g", &s.max_target_g, 1.0, 1e5}};
  for (auto& f : fs) {
    auto v = root->get_in_range(f.key, *f.v, f.lo, f.hi);
    if (!v) return std::unexpected(v.error());
    *f.v = *v;
  }
  auto lip = root->get_bool("lip_over_receiver", s.lip_over_receiver);
  if (!lip) return std::unexpected(lip.error());
  s.lip_over_receiver = *lip;
  auto rc = root->get_string("receiver_container", s.receiver_container);
  if (!rc) return std::unexpected(rc.error());
  s.receiver_container = *rc;
  return s;
}

}  // namespace sai::host::pour
