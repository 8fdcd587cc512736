#include "sim/pour/rom.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "shared/config/yaml_util.hpp"
#include "shared/io/atomic_file.hpp"

namespace sai::sim::pour {
namespace {

constexpr double kG = 9.81;
constexpr double kPi = std::numbers::pi;
constexpr int kSlices = 32;  // z slices of the cavity for the capacity integral

// Area of the part of a disc of radius r with x > x0.
double segment_area(double r, double x0) {
  if (x0 >= r) return 0.0;
  if (x0 <= -r) return kPi * r * r;
  return r * r * std::acos(x0 / r) - x0 * std::sqrt(r * r - x0 * x0);
}

Result<void> range(const std::string& where, const char* field, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    return make_error(ErrorCode::kInvalidArgument,
                      where + ": " + field + ": must be in [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "], got " + std::to_string(v));
  }
  return {};
}

// Head levels of the excess table: 0.5 mm * 1.35^k.
double head_level(int k) { return 0.0005 * std::pow(1.35, k); }

double ratio(double a, double b) {
  if (!(b > 0.0) || !(a > 0.0)) return 1.0;
  return std::clamp(a / b, 0.2, 5.0);
}

}  // namespace

Result<void> validate(const RomCoefficients& c, const std::string& where) {
  for (auto r : {range(where, "discharge", c.discharge, 1e-4, 3.0),
                 range(where, "yield_head_m", c.yield_head_m, 0.0, 0.03),
                 range(where, "onset_tau_s", c.onset_tau_s, 0.001, 5.0),
                 range(where, "film_fraction", c.film_fraction, 0.0, 0.6),
                 range(where, "fall_extra_s", c.fall_extra_s, 0.0, 2.0),
                 range(where, "ref_viscosity", c.ref_viscosity, 1e-6, 1e4),
                 range(where, "ref_cohesion", c.ref_cohesion, 0.0, 10.0),
                 range(where, "ref_adhesion", c.ref_adhesion, 0.0, 10.0)}) {
    if (!r) return r;
  }
  return {};
}

Result<RomTable> RomTable::load(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"liquids"});
  if (!keys) return std::unexpected(keys.error());
  auto liquids = root->child("liquids");
  if (!liquids) return std::unexpected(liquids.error());
  if (!liquids->is_map() || liquids->size() == 0) {
    return std::unexpected(
        liquids->error(ErrorCode::kInvalidArgument, "expected a map liquid name -> coefficients"));
  }
  RomTable t;
  for (const auto& kv : liquids->raw()) {
    const std::string name = kv.first.as<std::string>();
    auto n = liquids->child(name);
    if (!n) return std::unexpected(n.error());
    auto k =
        n->expect_keys({"discharge", "yield_head_m", "onset_tau_s", "film_fraction", "fall_extra_s",
                        "ref_viscosity", "ref_cohesion", "ref_adhesion", "rms_g"});
    if (!k) return std::unexpected(k.error());
    RomCoefficients c;
    double* fields[] = {&c.discharge,    &c.yield_head_m,  &c.onset_tau_s,  &c.film_fraction,
                        &c.fall_extra_s, &c.ref_viscosity, &c.ref_cohesion, &c.ref_adhesion};
    const char* names[] = {"discharge",    "yield_head_m",  "onset_tau_s",  "film_fraction",
                           "fall_extra_s", "ref_viscosity", "ref_cohesion", "ref_adhesion"};
    for (int i = 0; i < 8; ++i) {
      auto v = n->required_double(names[i]);
      if (!v) return std::unexpected(v.error());
      *fields[i] = *v;
    }
    auto ok = validate(c, file.string() + ": liquids." + name);
    if (!ok) return std::unexpected(ok.error());
    t.liquids[name] = c;
    auto rms = n->get_double("rms_g", -1.0);
    if (!rms) return std::unexpected(rms.error());
    if (*rms >= 0.0) t.rms_g[name] = *rms;
  }
  return t;
}

Result<void> RomTable::save(const std::filesystem::path& file) const {
  std::ostringstream o;
  o.precision(9);
  o << "# Reduced-order pouring model coefficients per liquid (sim/pour/rom.hpp), fitted to\n"
       "# RRS-PL pours by `sai-train calibrate` (docs/pournet.md).\nliquids:\n";
  for (const auto& [name, c] : liquids) {
    o << "  " << name << ": {discharge: " << c.discharge << ", yield_head_m: " << c.yield_head_m
      << ", onset_tau_s: " << c.onset_tau_s << ", film_fraction: " << c.film_fraction
      << ", fall_extra_s: " << c.fall_extra_s << ", ref_viscosity: " << c.ref_viscosity
      << ", ref_cohesion: " << c.ref_cohesion << ", ref_adhesion: " << c.ref_adhesion;
    if (auto r = rms_g.find(name); r != rms_g.end()) o << ", rms_g: " << r->second;
    o << "}\n";
  }
  return io::write_file_atomic(file, o.str());
}

RomPlant::RomPlant(const SceneConfig& config, const liquid::LiquidProfile& liquid,
                   const RomCoefficients& coefficients)
    : config_(config),
      source_shape_(config.source),
      receiver_shape_(config.receiver),
      coef_(coefficients),
      density_(liquid.density),
      pivot_(config.pivot),
      filter_(*filters::ButterworthDesign::lowpass(config.filter_order, config.sensor_rate_hz,
                                                   config.filter_cutoff_hz)),
      rng_(config.seed * 0x9E3779B97F4A7C15ull + 11) {
  // Domain randomisation moves the liquid away from the fitted one: scale the coefficients.
  coef_.discharge *= std::pow(ratio(coefficients.ref_viscosity, liquid.flex.viscosity), 0.2);
  coef_.yield_head_m *= ratio(liquid.flex.cohesion, coefficients.ref_cohesion);
  coef_.film_fraction = std::min(
      0.6, coef_.film_fraction * std::sqrt(ratio(liquid.flex.adhesion, coefficients.ref_adhesion)));
  substep_s_ = 1.0 / config.sensor_rate_hz;
}

Result<std::unique_ptr<RomPlant>> RomPlant::create(const SceneConfig& config,
                                                   const liquid::LiquidProfile& liquid,
                                                   const RomCoefficients& coefficients) {
  auto v1 = liquid::validate(config.source, "source container '" + config.source.name + "'");
  if (!v1) return std::unexpected(v1.error());
  auto v2 = liquid::validate(config.receiver, "receiving container '" + config.receiver.name + "'");
  if (!v2) return std::unexpected(v2.error());
  auto v3 = liquid::validate(liquid, "liquid '" + liquid.name + "'");
  if (!v3) return std::unexpected(v3.error());
  auto v4 = validate(coefficients, "ROM coefficients of '" + liquid.name + "'");
  if (!v4) return std::unexpected(v4.error());
  auto design = filters::ButterworthDesign::lowpass(config.filter_order, config.sensor_rate_hz,
                                                    config.filter_cutoff_hz);
  if (!design) return std::unexpected(design.error());
  if (!(config.sensor_rate_hz >= 20.0 && config.sensor_rate_hz <= 2000.0)) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "ROM: sensor_rate_hz must be in [20, 2000], got " + std::to_string(config.sensor_rate_hz));
  }
  std::unique_ptr<RomPlant> p(new RomPlant(config, liquid, coefficients));
  const liquid::ContainerShape& s = p->source_shape_;
  const double depth = config.source.depth;
  const double fill_m3 = config.particles > 0
                             ? config.particles * std::pow(config.solver.rest_distance, 3)
                             : config.fill_ml * 1e-6;
  const double cavity = s.volume_below(depth);
  if (!(fill_m3 > 0.0) || fill_m3 > 0.98 * cavity) {
    return make_error(ErrorCode::kInvalidArgument, "ROM: fill " + std::to_string(fill_m3 * 1e6) +
                                                       " ml does not fit container '" +
                                                       config.source.name + "' (" +
                                                       std::to_string(cavity * 1e6) + " ml)");
  }
  // Lip: the rim point that is lowest when tilted towards +x (the rim's radius at the top).
  p->r_lip_ = s.inner_radius_at(depth - 1e-4);
  p->rim_z_ = s.rim_height(0.0);
  // Capacity table: V(h, theta) = sum over z slices of the disc segment below the plane.
  std::array<double, kSlices> radius{};
  const double dz = depth / kSlices;
  for (int k = 0; k < kSlices; ++k)
    radius[static_cast<std::size_t>(k)] = s.inner_radius_at((k + 0.5) * dz);
  auto volume_below_level = [&](double h, double c, double sn) {
    double v = 0.0;
    for (int k = 0; k < kSlices; ++k) {
      const double z = (k + 0.5) * dz;
      const double r = radius[static_cast<std::size_t>(k)];
      if (sn > 1e-9) {
        v += segment_area(r, (z * c - h) / sn) * dz;
      } else if (z * c < h) {
        v += kPi * r * r * dz;
      }
    }
    return v;
  };
  constexpr int kRim = 72;
  std::array<double, kRim> rim_r{}, rim_z{}, rim_cos{};
  for (int a = 0; a < kRim; ++a) {
    const double phi = 2.0 * kPi * a / kRim;
    rim_z[static_cast<std::size_t>(a)] = s.rim_height(phi);
    rim_r[static_cast<std::size_t>(a)] = s.inner_radius_at(s.rim_height(phi) - 1e-4);
    rim_cos[static_cast<std::size_t>(a)] = std::cos(phi);
  }
  for (int i = 0; i < kTableSize; ++i) {
    const double th = i * kPi / (kTableSize - 1);
    const double c = std::cos(th), sn = std::sin(th);
    double h_lip = 1e9;
    for (std::size_t a = 0; a < kRim; ++a) {
      h_lip = std::min(h_lip, -rim_r[a] * rim_cos[a] * sn + rim_z[a] * c);
    }
    const double below = volume_below_level(h_lip, c, sn);
    const double cap = std::min(cavity, below);
    auto& row = p->above_[static_cast<std::size_t>(i)];
    double prev = 0.0;
    for (int k = 0; k < kHeads; ++k) {
      const double v = volume_below_level(h_lip + head_level(k), c, sn) - below;
      prev = std::max(prev + 1e-12, v);  // strictly increasing (invertible)
      row[static_cast<std::size_t>(k)] = prev;
    }
    p->cap_[static_cast<std::size_t>(i)] = cap;
  }
  // Monotone capacity (numerical noise must not make more tilt pour less).
  for (int i = 1; i < kTableSize; ++i) {
    p->cap_[static_cast<std::size_t>(i)] =
        std::min(p->cap_[static_cast<std::size_t>(i)], p->cap_[static_cast<std::size_t>(i - 1)]);
  }
  p->v_ = fill_m3;
  p->v_film_ = p->coef_.film_fraction * fill_m3;
  p->initial_g_ = fill_m3 * p->density_ * 1000.0;
  p->receiver_capacity_g_ =
      p->receiver_shape_.volume_below(config.receiver.depth) * p->density_ * 1000.0;
  p->filter_.reset_to({config.receiver.mass_kg * kG});
  p->sample_sensor();
  return p;
}

double RomPlant::capacity_m3(double tilt_rad) const {
  const double x = std::clamp(tilt_rad, 0.0, kPi) / kPi * (kTableSize - 1);
  const int i = std::min(static_cast<int>(x), kTableSize - 2);
  const double f = x - i;
  return cap_[static_cast<std::size_t>(i)] * (1.0 - f) + cap_[static_cast<std::size_t>(i + 1)] * f;
}

double RomPlant::head_m(double tilt_rad, double excess) const {
  if (excess <= 0.0) return 0.0;
  const double x = std::clamp(tilt_rad, 0.0, kPi) / kPi * (kTableSize - 1);
  const int i = std::min(static_cast<int>(x), kTableSize - 2);
  const double f = x - i;
  auto row_head = [&](const std::array<double, kHeads>& row) {
    if (excess <= row[0]) return head_level(0) * excess / row[0];
    for (int k = 1; k < kHeads; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (excess <= row[kk]) {
        const double s = (excess - row[kk - 1]) / (row[kk] - row[kk - 1]);
        return head_level(k - 1) + s * (head_level(k) - head_level(k - 1));
      }
    }
    return head_level(kHeads - 1);  // more than the table: the largest head
  };
  return row_head(above_[static_cast<std::size_t>(i)]) * (1.0 - f) +
         row_head(above_[static_cast<std::size_t>(i + 1)]) * f;
}

Eigen::Isometry3d RomPlant::source_pose() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = pivot_;
  t.rotate(Eigen::AngleAxisd(tilt_, Eigen::Vector3d::UnitY()));
  t.translate(Eigen::Vector3d(0, 0, -config_.grasp_height));
  return t;
}

void RomPlant::advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad) {
  interpolate_motion(duration, substep_s_, pivot_, tilt_, pivot, tilt_rad,
                     [&] { substep(substep_s_); });
}

void RomPlant::substep(double dt) {
  t_ += dt;
  // Outflow over the lip.
  const double cap = capacity_m3(tilt_);
  const double excess = std::max(0.0, v_ - v_film_ - cap);
  double target_q = 0.0;
  if (excess > 0.0) {
    const double sn = std::max(std::sin(tilt_), 1e-3);
    const double head = head_m(tilt_, excess);
    const double c = std::clamp(1.0 - head / (r_lip_ * sn), -1.0, 1.0);
    const double half = std::min(std::acos(c), 0.5 * kPi);
    const double b = 2.0 * r_lip_ * std::sin(half);
    const double d = std::max(0.0, head - coef_.yield_head_m);
    target_q = coef_.discharge * (2.0 / 3.0) * std::sqrt(2.0 * kG) * b * d * std::sqrt(d);
  }
  q_ += (target_q - q_) * std::min(1.0, dt / coef_.onset_tau_s);
  double dv = std::clamp(q_ * dt, 0.0, excess);
  if (dv <= 0.0) q_ = std::min(q_, target_q);
  v_ -= dv;
  // Landing: lip position, jet throw, fall time to the receiver's liquid surface.
  if (dv > 0.0) {
    const Eigen::Isometry3d pose = source_pose();
    const Eigen::Vector3d lip = pose * Eigen::Vector3d(r_lip_, 0.0, rim_z_);
    const double head = head_m(tilt_, excess);
    // Overflow leaves the crest at about the critical velocity sqrt(g d), along the source's
    // outward axis; past 90 deg (mouth facing down) it falls from the lip without a forward throw.
    const double vjet = std::sqrt(kG * head);
    const Eigen::Vector3d out = pose.linear() * Eigen::Vector3d::UnitX();
    const double vx = vjet * std::max(0.0, out.x()), vz = vjet * out.z();
    const Eigen::Vector3d rc = config_.receiver_position;
    const double floor_z = rc.z() + config_.receiver.bottom_thickness;
    const double drop = std::max(0.0, lip.z() - floor_z);
    // z(t) = drop + vz t - g t^2 / 2 = 0
    const double t_fall = (vz + std::sqrt(vz * vz + 2.0 * kG * drop)) / kG;
    const double land_x = lip.x() + vx * t_fall - rc.x(), land_y = lip.y() - rc.y();
    const double rin = 0.5 * config_.receiver.inner_diameter;
    const bool inside = land_x * land_x + land_y * land_y < rin * rin;
    int delay = static_cast<int>(std::lround((t_fall + coef_.fall_extra_s) / dt));
    delay = std::clamp(delay, 1, kFlightSlots - 1);
    const int at = (slot_ + delay) % kFlightSlots;
    const double g = dv * density_ * 1000.0;
    // One landing place per slot: a second stream landing in the same slot is accounted now.
    if (flight_[static_cast<std::size_t>(at)] > 0.0 &&
        (flight_in_[static_cast<std::size_t>(at)] != 0) != inside) {
      (inside ? receiver_g_ : spilled_g_) += g;
    } else {
      flight_[static_cast<std::size_t>(at)] += g;
      flight_in_[static_cast<std::size_t>(at)] = inside ? 1 : 0;
      in_flight_g_ += g;
    }
  }
  slot_ = (slot_ + 1) % kFlightSlots;
  const double arrive = flight_[static_cast<std::size_t>(slot_)];
  if (arrive > 0.0) {
    if (flight_in_[static_cast<std::size_t>(slot_)] != 0) {
      const double room = std::max(0.0, receiver_capacity_g_ - receiver_g_);
      const double in = std::min(room, arrive);
      receiver_g_ += in;
      spilled_g_ += arrive - in;
    } else {
      spilled_g_ += arrive;
    }
    in_flight_g_ -= arrive;
    flight_[static_cast<std::size_t>(slot_)] = 0.0;
  }
  sample_sensor();
}

void RomPlant::sample_sensor() {
  const double true_n = (config_.receiver.mass_kg + receiver_g_ * 1e-3) * kG;
  const double raw = true_n + config_.sensor_noise_n * noise_(rng_);
  const double filtered = filter_.apply_channel(0, raw);
  measured_g_ = (filtered / kG - config_.receiver.mass_kg) * 1000.0;
}

PlantMasses RomPlant::masses() const {
  PlantMasses m;
  m.source_g = v_ * density_ * 1000.0;
  m.receiver_g = receiver_g_;
  m.spilled_g = spilled_g_ + std::max(0.0, in_flight_g_);
  m.in_flight_g = std::max(0.0, in_flight_g_);
  return m;
}

bool RomPlant::containers_collide() const {
  // Same test as PourScene::containers_collide: the source's outer surface against the receiver.
  const liquid::ContainerSpec& s = config_.source;
  const double ro = 0.5 * s.inner_diameter + s.wall_thickness;
  const Eigen::Isometry3d sp = source_pose();
  const Eigen::Vector3d rc = config_.receiver_position;
  const double top = rc.z() + receiver_shape_.z_max() + config_.receiver.bottom_thickness;
  const double rr = receiver_shape_.bound_radius();
  for (int k = 0; k < 24; ++k) {
    const double a = 2.0 * kPi * k / 24.0;
    for (double z : {-s.bottom_thickness, 0.5 * s.depth, s.depth}) {
      const Eigen::Vector3d w = sp * Eigen::Vector3d(ro * std::cos(a), ro * std::sin(a), z);
      if (w.z() > top) continue;
      const Eigen::Vector3d q = w - rc - Eigen::Vector3d(0, 0, config_.receiver.bottom_thickness);
      if (q.x() * q.x() + q.y() * q.y() > rr * rr) continue;
      float nx, ny, nz;
      if (receiver_shape_.signed_distance(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                          static_cast<float>(q.z()), nx, ny, nz) < 0.0f)
        return true;
    }
  }
  return false;
}

PlantFactory rom_plant(RomTable table) {
  return [table = std::move(table)](
             const SceneConfig& sc,
             const liquid::LiquidProfile& lp) -> Result<std::unique_ptr<PourPlant>> {
    auto it = table.liquids.find(lp.name);
    if (it == table.liquids.end()) {
      std::string known;
      for (const auto& [n, c] : table.liquids) known += (known.empty() ? "" : ", ") + n;
      return make_error(ErrorCode::kInvalidArgument,
                        "ROM: no coefficients for liquid '" + lp.name + "' (table has: " + known +
                            "); run `sai-train calibrate --liquid " + lp.name + "`");
    }
    auto p = RomPlant::create(sc, lp, it->second);
    if (!p) return std::unexpected(p.error());
    return std::unique_ptr<PourPlant>(std::move(*p));
  };
}

}  // namespace sai::sim::pour
