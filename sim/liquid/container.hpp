// Rigid containers for the PBF solver: cylindrical cups and bottles as solids of revolution.
//
// A container is described in its own frame: z is the axis (up when upright), the origin is the
// centre of the inner bottom surface, the liquid cavity is z in (0, rim) and rho < inner radius.
// The solid is the (rho, z) polygon of the wall and bottom revolved about z (built from inner
// diameter, depth, wall thickness, bottom thickness and the optional lip flare and bottle neck);
// an optional spout is a notch in the rim of `spout_width_rad` around local +x, `spout_depth`
// deep. Promises: signed_distance() is exact for the revolved polygon (negative inside the solid);
// in_cavity() is the test used for mass accounting (a particle inside is "in" the container).
// Files: config/containers/*.yaml (docs/pouring.md); load errors name the file and the field.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::sim::liquid {

struct ContainerSpec {
  std::string name = "cup";
  double inner_diameter = 0.07;   // m
  double depth = 0.09;            // m, inner bottom to rim
  double wall_thickness = 0.003;  // m
  double bottom_thickness = 0.004;
  double lip_width = 0.0;        // m, outward flare of the wall at the rim (0: none)
  double lip_height = 0.0;       // m, height over which the flare happens
  double neck_diameter = 0.0;    // m, bottle neck inner diameter (0: no neck)
  double neck_height = 0.0;      // m, straight neck length below the rim
  double spout_width_rad = 0.0;  // angular width of the rim notch around local +x (0: none)
  double spout_depth = 0.0;      // m, how far the rim is lowered in the notch
  double mass_kg = 0.15;         // empty container (for the weighing model)
};

// Checks ranges and consistency (e.g. neck narrower than the body); `where` prefixes messages.
Result<void> validate(const ContainerSpec& spec, const std::string& where);
Result<ContainerSpec> load_container(const std::filesystem::path& file);
// config_dir/containers/<name>.yaml
Result<ContainerSpec> load_container_named(const std::filesystem::path& config_dir,
                                           const std::string& name);

struct Vec2 {
  float r = 0.0f;
  float z = 0.0f;
};

class ContainerShape {
 public:
  explicit ContainerShape(const ContainerSpec& spec);

  const ContainerSpec& spec() const { return spec_; }
  // Signed distance from local point (x, y, z) to the solid and the outward unit normal there.
  float signed_distance(float x, float y, float z, float& nx, float& ny, float& nz) const;
  // Bounding cylinder of the solid: rho <= bound_radius(), z in [z_min(), z_max()].
  float bound_radius() const { return bound_r_; }
  float z_min() const { return z_min_; }
  float z_max() const { return z_max_; }
  // Points with rho < clear_radius() and z > 0 are inside the cavity, away from every wall
  // except the bottom (fast path of the collision test).
  float clear_radius() const { return clear_r_; }
  bool in_cavity(float x, float y, float z) const;
  double inner_radius_at(double z) const;
  double rim_height(double angle_rad) const;
  double volume_below(double z) const;  // cavity volume below height z (upright), m^3
  // (rho, z) outline polygon(s) for drawing: [0] full rim, [1] spout section (if any).
  const std::vector<std::vector<Vec2>>& outlines() const { return polys_; }

 private:
  float polygon_distance(const std::vector<Vec2>& poly, float r, float z, float& gr,
                         float& gz) const;

  ContainerSpec spec_;
  std::vector<std::vector<Vec2>> polys_;
  float bound_r_ = 0, z_min_ = 0, z_max_ = 0, clear_r_ = 0;
  float spout_cos_ = 2.0f;  // cos(half width); > 1 when there is no spout
};

}  // namespace sai::sim::liquid
