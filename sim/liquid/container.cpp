#include "sim/liquid/container.hpp"

#include <cmath>
#include <numbers>

#include "shared/config/yaml_util.hpp"

namespace sai::sim::liquid {
namespace {

std::vector<Vec2> build_polygon(const ContainerSpec& s, double depth) {
  const double ri = 0.5 * s.inner_diameter;
  const double ro = ri + s.wall_thickness;
  const double b = s.bottom_thickness;
  const double t = s.wall_thickness;
  std::vector<Vec2> p;
  auto add = [&p](double r, double z) {
    p.push_back({static_cast<float>(r), static_cast<float>(z)});
  };
  add(0.0, -b);
  add(ro, -b);
  if (s.neck_diameter > 0.0) {
    const double rn = 0.5 * s.neck_diameter;
    const double zn = depth - s.neck_height;
    const double zs = zn - (ri - rn);
    const double up = t * (std::numbers::sqrt2 - 1.0);
    add(ro, zs + up);
    add(rn + t, zn + up);
    add(rn + t, depth);
    add(rn, depth);
    add(rn, zn);
    add(ri, zs);
  } else if (s.lip_width > 0.0 && s.lip_height > 0.0) {
    add(ro, depth - s.lip_height);
    add(ro + s.lip_width, depth);
    add(ri + s.lip_width, depth);
    add(ri, depth - s.lip_height);
  } else {
    add(ro, depth);
    add(ri, depth);
  }
  add(ri, 0.0);
  add(0.0, 0.0);
  return p;
}

Error field_error(const std::string& where, const std::string& field, double value,
                  const std::string& what) {
  return Error{ErrorCode::kInvalidArgument,
               where + ": " + field + ": " + what + ", got " + std::to_string(value)};
}

}  // namespace

Result<void> validate(const ContainerSpec& s, const std::string& where) {
  auto positive = [&](const char* f, double v, double lo, double hi) -> Result<void> {
    if (!(v >= lo && v <= hi)) {
      return std::unexpected(field_error(where, f, v,
                                         "must be in [" + std::to_string(lo) + ", " +
                                             std::to_string(hi) + "] (metres, kg or rad)"));
    }
    return {};
  };
  for (auto r : {positive("inner_diameter", s.inner_diameter, 0.01, 0.5),
                 positive("depth", s.depth, 0.01, 0.5),
                 positive("wall_thickness", s.wall_thickness, 0.001, 0.05),
                 positive("bottom_thickness", s.bottom_thickness, 0.001, 0.05),
                 positive("lip_width", s.lip_width, 0.0, 0.05),
                 positive("lip_height", s.lip_height, 0.0, 0.05),
                 positive("neck_diameter", s.neck_diameter, 0.0, 0.5),
                 positive("neck_height", s.neck_height, 0.0, 0.5),
                 positive("spout_width_rad", s.spout_width_rad, 0.0, std::numbers::pi),
                 positive("spout_depth", s.spout_depth, 0.0, 0.05),
                 positive("mass_kg", s.mass_kg, 0.0, 10.0)}) {
    if (!r) return r;
  }
  if (s.neck_diameter > 0.0) {
    if (s.neck_diameter >= s.inner_diameter) {
      return std::unexpected(field_error(
          where, "neck_diameter", s.neck_diameter,
          "must be smaller than inner_diameter (" + std::to_string(s.inner_diameter) + ")"));
    }
    const double shoulder = 0.5 * (s.inner_diameter - s.neck_diameter);
    if (s.neck_height + shoulder >= s.depth) {
      return std::unexpected(field_error(where, "neck_height", s.neck_height,
                                         "neck plus shoulder must be shorter than depth"));
    }
  }
  if (s.lip_height >= s.depth) {
    return std::unexpected(field_error(where, "lip_height", s.lip_height, "must be below depth"));
  }
  if (s.spout_depth >= s.depth) {
    return std::unexpected(
        field_error(where, "spout_depth", s.spout_depth, "must be smaller than depth"));
  }
  return {};
}

Result<ContainerSpec> load_container(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"name", "inner_diameter", "depth", "wall_thickness",
                                 "bottom_thickness", "lip_width", "lip_height", "neck_diameter",
                                 "neck_height", "spout_width_deg", "spout_depth", "mass_kg"});
  if (!keys) return std::unexpected(keys.error());
  ContainerSpec s;
  auto name = root->get_string("name", file.stem().string());
  if (!name) return std::unexpected(name.error());
  s.name = *name;
  struct Field {
    const char* key;
    double* out;
    bool required;
  };
  double spout_deg = 0.0;
  const Field fields[] = {{"inner_diameter", &s.inner_diameter, true},
                          {"depth", &s.depth, true},
                          {"wall_thickness", &s.wall_thickness, true},
                          {"bottom_thickness", &s.bottom_thickness, false},
                          {"lip_width", &s.lip_width, false},
                          {"lip_height", &s.lip_height, false},
                          {"neck_diameter", &s.neck_diameter, false},
                          {"neck_height", &s.neck_height, false},
                          {"spout_width_deg", &spout_deg, false},
                          {"spout_depth", &s.spout_depth, false},
                          {"mass_kg", &s.mass_kg, false}};
  for (const Field& f : fields) {
    auto v = f.required ? root->required_double(f.key) : root->get_double(f.key, *f.out);
    if (!v) return std::unexpected(v.error());
    *f.out = *v;
  }
  s.spout_width_rad = spout_deg * std::numbers::pi / 180.0;
  auto ok = validate(s, file.string());
  if (!ok) {
    Error e = ok.error();
    e.message += " (fix the value in the container file; see docs/pouring.md)";
    return std::unexpected(e);
  }
  return s;
}

Result<ContainerSpec> load_container_named(const std::filesystem::path& config_dir,
                                           const std::string& name) {
  const auto file = config_dir / "containers" / (name + ".yaml");
  if (!std::filesystem::exists(file)) {
    return make_error(ErrorCode::kNotFound, file.string() +
                                                ": no such container file; known "
                                                "containers are the *.yaml files in " +
                                                (config_dir / "containers").string());
  }
  return load_container(file);
}

ContainerShape::ContainerShape(const ContainerSpec& spec) : spec_(spec) {
  polys_.push_back(build_polygon(spec, spec.depth));
  if (spec.spout_width_rad > 0.0 && spec.spout_depth > 0.0) {
    polys_.push_back(build_polygon(spec, spec.depth - spec.spout_depth));
    spout_cos_ = static_cast<float>(std::cos(0.5 * spec.spout_width_rad));
  }
  for (const Vec2& v : polys_[0]) bound_r_ = std::max(bound_r_, v.r);
  z_min_ = static_cast<float>(-spec.bottom_thickness);
  z_max_ = static_cast<float>(spec.depth);
  const double ri = 0.5 * spec.inner_diameter;
  clear_r_ = static_cast<float>(spec.neck_diameter > 0.0 ? 0.5 * spec.neck_diameter : ri);
}

float ContainerShape::polygon_distance(const std::vector<Vec2>& poly, float r, float z, float& gr,
                                       float& gz) const {
  float best = 1e30f;
  bool inside = false;
  const std::size_t n = poly.size();
  float cr = 0, cz = 0;  // closest point
  float er = 1, ez = 0;  // normal of the closest edge (fallback)
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = poly[j];
    const Vec2 b = poly[i];
    if ((a.z > z) != (b.z > z)) {
      const float rc = a.r + (z - a.z) * (b.r - a.r) / (b.z - a.z);
      if (r < rc) inside = !inside;
    }
    if (a.r == 0.0f && b.r == 0.0f) continue;  // the axis is not a surface
    const float dr = b.r - a.r, dz = b.z - a.z;
    const float len2 = dr * dr + dz * dz;
    float t = ((r - a.r) * dr + (z - a.z) * dz) / len2;
    t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
    const float pr = a.r + t * dr, pz = a.z + t * dz;
    const float d2 = (r - pr) * (r - pr) + (z - pz) * (z - pz);
    if (d2 < best) {
      best = d2;
      cr = pr;
      cz = pz;
      const float il = 1.0f / std::sqrt(len2);
      er = dz * il;  // outward for a counter-clockwise polygon
      ez = -dr * il;
    }
  }
  const float d = std::sqrt(best);
  if (d > 1e-7f) {
    const float s = inside ? -1.0f : 1.0f;
    gr = s * (r - cr) / d;
    gz = s * (z - cz) / d;
  } else {
    gr = er;
    gz = ez;
  }
  return inside ? -d : d;
}

float ContainerShape::signed_distance(float x, float y, float z, float& nx, float& ny,
                                      float& nz) const {
  const float rho = std::sqrt(x * x + y * y);
  float ux = 1.0f, uy = 0.0f;
  if (rho > 1e-9f) {
    ux = x / rho;
    uy = y / rho;
  }
  const std::vector<Vec2>& poly = (polys_.size() > 1 && ux > spout_cos_) ? polys_[1] : polys_[0];
  float gr = 0, gz = 0;
  const float d = polygon_distance(poly, rho, z, gr, gz);
  nx = gr * ux;
  ny = gr * uy;
  nz = gz;
  return d;
}

double ContainerShape::inner_radius_at(double z) const {
  const ContainerSpec& s = spec_;
  const double ri = 0.5 * s.inner_diameter;
  if (s.neck_diameter > 0.0) {
    const double rn = 0.5 * s.neck_diameter;
    const double zn = s.depth - s.neck_height;
    const double zs = zn - (ri - rn);
    if (z <= zs) return ri;
    if (z >= zn) return rn;
    return ri - (z - zs);
  }
  if (s.lip_width > 0.0 && s.lip_height > 0.0 && z > s.depth - s.lip_height) {
    return ri + s.lip_width * (z - (s.depth - s.lip_height)) / s.lip_height;
  }
  return ri;
}

double ContainerShape::rim_height(double angle_rad) const {
  if (polys_.size() > 1 && std::cos(angle_rad) > spout_cos_) return spec_.depth - spec_.spout_depth;
  return spec_.depth;
}

bool ContainerShape::in_cavity(float x, float y, float z) const {
  if (z < 0.0f || z > z_max_) return false;
  const float rho2 = x * x + y * y;
  if (rho2 < clear_r_ * clear_r_ && polys_.size() == 1) return true;
  const double rho = std::sqrt(static_cast<double>(rho2));
  if (rho >= inner_radius_at(z)) return false;
  const double angle = std::atan2(static_cast<double>(y), static_cast<double>(x));
  return z <= rim_height(angle);
}

double ContainerShape::volume_below(double z) const {
  const int n = 400;
  const double top = std::min(z, spec_.depth);
  if (top <= 0.0) return 0.0;
  double v = 0.0;
  const double dz = top / n;
  for (int i = 0; i < n; ++i) {
    const double r = inner_radius_at((i + 0.5) * dz);
    v += std::numbers::pi * r * r * dz;
  }
  return v;
}

}  // namespace sai::sim::liquid
