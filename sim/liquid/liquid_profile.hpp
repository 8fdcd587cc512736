// Liquid profiles: the PBF solver's material parameters for one liquid, plus the FleX values of
// the dissertation (Tables 3.5 / 6.2) they were derived from. Files: config/liquids/*.yaml;
// docs/liquids.md explains each field and how FleX's parameters map onto this solver.
// Load errors name the file and the field and say what range is valid.
#pragma once

#include <filesystem>
#include <string>

#include "shared/error.hpp"

namespace sai::sim::liquid {

// FleX parameters as listed in the dissertation (documentation and PourNet's observation).
struct FlexParams {
  double adhesion = 0.0;
  double cohesion = 0.0;
  double surface_tension = 0.0;
  double viscosity = 0.0;
  double static_friction = 0.0;
  double dynamic_friction = 0.0;
  double dissipation = 0.0;
  double damping = 0.0;
};

struct LiquidProfile {
  std::string name = "water";
  double density = 1000.0;    // kg/m^3 (Table 3.3 or common values)
  double viscosity_cp = 1.0;  // measured dynamic viscosity (Table 3.4 or common values), cP
  // Solver parameters (all dimensionless unless noted; see docs/liquids.md).
  double xsph_viscosity = 0.01;   // [0, 1]: fraction of the neighbour-average velocity blended in
  int viscosity_passes = 1;       // XSPH smoothing passes per substep, [1, 8]
  double vorticity = 0.0;         // vorticity confinement strength, m/s ([0, 1])
  double cohesion = 0.0;          // inter-particle attraction, in units of g ([0, 5])
  double adhesion = 0.0;          // attraction to solid surfaces, in units of g ([0, 5])
  double surface_tension = 0.02;  // s_corr k (eq. 2.79) relative to the constraint scale, [0, 0.2]
  double static_friction = 0.1;   // particle-solid, [0, 5]
  double dynamic_friction = 0.1;  // particle-solid, [0, 5]
  double wall_drag = 0.0;         // tangential velocity fraction removed near a wall per substep
  double damping = 0.0;           // global velocity damping, 1/s ([0, 50])
  FlexParams flex;
};

Result<void> validate(const LiquidProfile& p, const std::string& where);
Result<LiquidProfile> load_liquid_profile(const std::filesystem::path& file);
// config_dir/liquids/<name>.yaml
Result<LiquidProfile> load_liquid_named(const std::filesystem::path& config_dir,
                                        const std::string& name);

}  // namespace sai::sim::liquid
