#include "sim/liquid/liquid_profile.hpp"

#include "shared/config/yaml_util.hpp"

namespace sai::sim::liquid {
namespace {

Result<void> range(const std::string& where, const char* field, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    return make_error(ErrorCode::kInvalidArgument,
                      where + ": " + field + ": must be in [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "], got " + std::to_string(v) +
                          " (fix the liquid profile; see docs/liquids.md)");
  }
  return {};
}

}  // namespace

Result<void> validate(const LiquidProfile& p, const std::string& where) {
  for (auto r : {range(where, "density", p.density, 100.0, 5000.0),
                 range(where, "viscosity_cp", p.viscosity_cp, 0.0, 1e6),
                 range(where, "xsph_viscosity", p.xsph_viscosity, 0.0, 1.0),
                 range(where, "viscosity_passes", p.viscosity_passes, 1, 8),
                 range(where, "vorticity", p.vorticity, 0.0, 1.0),
                 range(where, "cohesion", p.cohesion, 0.0, 5.0),
                 range(where, "adhesion", p.adhesion, 0.0, 5.0),
                 range(where, "surface_tension", p.surface_tension, 0.0, 0.2),
                 range(where, "static_friction", p.static_friction, 0.0, 5.0),
                 range(where, "dynamic_friction", p.dynamic_friction, 0.0, 5.0),
                 range(where, "wall_drag", p.wall_drag, 0.0, 1.0),
                 range(where, "damping", p.damping, 0.0, 50.0)}) {
    if (!r) return r;
  }
  return {};
}

Result<LiquidProfile> load_liquid_profile(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys =
      root->expect_keys({"name", "density", "viscosity_cp", "xsph_viscosity", "viscosity_passes",
                         "vorticity", "cohesion", "adhesion", "surface_tension", "static_friction",
                         "dynamic_friction", "wall_drag", "damping", "flex", "source"});
  if (!keys) return std::unexpected(keys.error());
  LiquidProfile p;
  auto name = root->get_string("name", file.stem().string());
  if (!name) return std::unexpected(name.error());
  p.name = *name;
  struct Field {
    const char* key;
    double* out;
    bool required;
  };
  const Field fields[] = {{"density", &p.density, true},
                          {"viscosity_cp", &p.viscosity_cp, true},
                          {"xsph_viscosity", &p.xsph_viscosity, true},
                          {"vorticity", &p.vorticity, false},
                          {"cohesion", &p.cohesion, false},
                          {"adhesion", &p.adhesion, false},
                          {"surface_tension", &p.surface_tension, false},
                          {"static_friction", &p.static_friction, false},
                          {"dynamic_friction", &p.dynamic_friction, false},
                          {"wall_drag", &p.wall_drag, false},
                          {"damping", &p.damping, false}};
  for (const Field& f : fields) {
    auto v = f.required ? root->required_double(f.key) : root->get_double(f.key, *f.out);
    if (!v) return std::unexpected(v.error());
    *f.out = *v;
  }
  auto passes = root->get_int("viscosity_passes", p.viscosity_passes);
  if (!passes) return std::unexpected(passes.error());
  p.viscosity_passes = *passes;
  if (root->has("flex")) {
    auto flex = root->child("flex");
    if (!flex) return std::unexpected(flex.error());
    auto fk =
        flex->expect_keys({"adhesion", "cohesion", "surface_tension", "viscosity",
                           "static_friction", "dynamic_friction", "dissipation", "damping",
                           "solid_rest", "fluid_rest", "particle_friction", "buoyancy", "table"});
    if (!fk) return std::unexpected(fk.error());
    const Field ff[] = {{"adhesion", &p.flex.adhesion, false},
                        {"cohesion", &p.flex.cohesion, false},
                        {"surface_tension", &p.flex.surface_tension, false},
                        {"viscosity", &p.flex.viscosity, false},
                        {"static_friction", &p.flex.static_friction, false},
                        {"dynamic_friction", &p.flex.dynamic_friction, false},
                        {"dissipation", &p.flex.dissipation, false},
                        {"damping", &p.flex.damping, false}};
    for (const Field& f : ff) {
      auto v = flex->get_double(f.key, 0.0);
      if (!v) return std::unexpected(v.error());
      *f.out = *v;
    }
  }
  auto ok = validate(p, file.string());
  if (!ok) return std::unexpected(ok.error());
  return p;
}

Result<LiquidProfile> load_liquid_named(const std::filesystem::path& config_dir,
                                        const std::string& name) {
  const auto file = config_dir / "liquids" / (name + ".yaml");
  if (!std::filesystem::exists(file)) {
    return make_error(ErrorCode::kNotFound,
                      file.string() +
                          ": no such liquid profile; known liquids are the *.yaml "
                          "files in " +
                          (config_dir / "liquids").string());
  }
  return load_liquid_profile(file);
}

}  // namespace sai::sim::liquid
