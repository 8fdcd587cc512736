// RomPlant: the reduced-order model of a pour (issue 15 §2), a PourPlant that is ~10^4x faster
// than RRS-PL, for training PourNet.
//
// State: liquid volume V in the source, the outflow q (m^3/s), the liquid in flight (a ring of
// fixed capacity indexed by arrival substep), the receiver and spilled masses, the sensor filter.
// Per substep (1 / sensor_rate_hz):
//   * capacity V_cap(theta): cavity volume below the lowest rim point at tilt theta (the free
//     surface is horizontal), from the container's geometry (ContainerShape::inner_radius_at and
//     rim_height, so necks and spouts count), and the volume above the lip for heads d_k
//     (0.5 mm * 1.35^k, k < 16): tabulated per episode over theta in [0, pi] (2 deg).
//   * head over the lip d from the excess V - V_film - V_cap (inverse of that table); weir law
//     through the rim arc below
//     the surface (chord width b(d)):  Q = C_d * 2/3 * sqrt(2 g) * b * max(0, d - d_yield)^1.5,
//     C_d viscosity-dependent, d_yield cohesion-dependent (fitted per liquid, scaled under
//     domain randomisation); onset lag q += (Q - q) dt / tau; q dt never exceeds the excess.
//   * the outflow leaves the lip, falls (free fall from the lip to the receiver's liquid surface
//     plus a fitted extra delay) and lands at the lip's x plus the jet's forward throw (crest
//     velocity sqrt(g d), none once the mouth faces down): inside the
//     receiver's inner radius it is poured, outside it is spilled.
//   * V_film = film_fraction * initial volume (adhesion) never leaves the source.
//   * the receiver is weighed like PourScene: (tare + liquid) g + N(0, sensor_noise_n) at
//     sensor_rate_hz, then the same Butterworth low-pass.
// Promises: mass is conserved exactly (source + receiver + spilled incl. in flight = initial);
// more tilt never pours less (the capacity decreases with tilt); allocation-free advance().
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include "sim/pour/pour_plant.hpp"

namespace sai::sim::pour {

struct RomCoefficients {
  double discharge = 0.6;      // C_d of the weir law, (0, 3]
  double yield_head_m = 0.0;   // head that must be exceeded before liquid flows, [0, 0.03] m
  double onset_tau_s = 0.05;   // first-order lag of the outflow, [0.001, 5] s
  double film_fraction = 0.0;  // share of the initial volume that stays on the walls, [0, 0.6]
  double fall_extra_s = 0.0;   // delay beyond free fall from lip to receiver, [0, 2] s
  // FleX values of the liquid the coefficients were fitted on: a randomised liquid scales
  // C_d by (viscosity_ref / viscosity)^0.2, d_yield by cohesion / cohesion_ref and the film by
  // sqrt(adhesion / adhesion_ref), each ratio clamped to [0.2, 5].
  double ref_viscosity = 0.01, ref_cohesion = 0.001, ref_adhesion = 0.0001;
};

Result<void> validate(const RomCoefficients& c, const std::string& where);

// Coefficients per liquid name (config/train/rom.yaml, written by `sai-train calibrate`).
struct RomTable {
  std::map<std::string, RomCoefficients> liquids;
  std::map<std::string, double> rms_g;  // fit error against RRS-PL (documentation)
  static Result<RomTable> load(const std::filesystem::path& file);
  Result<void> save(const std::filesystem::path& file) const;  // atomic
};

class RomPlant final : public PourPlant {
 public:
  static Result<std::unique_ptr<RomPlant>> create(const SceneConfig& config,
                                                  const liquid::LiquidProfile& liquid,
                                                  const RomCoefficients& coefficients);

  void advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad) override;
  double measured_receiver_g() const override { return measured_g_; }
  double tilt() const override { return tilt_; }
  Eigen::Vector3d pivot() const override { return pivot_; }
  bool containers_collide() const override;
  PlantMasses masses() const override;
  double initial_g() const override { return initial_g_; }
  double time() const override { return t_; }
  const SceneConfig& config() const override { return config_; }

  // Geometry (tests): capacity below the lip, head over the lip for an excess volume.
  double capacity_m3(double tilt_rad) const;
  double head_m(double tilt_rad, double excess_m3) const;
  double true_receiver_g() const { return receiver_g_; }
  const RomCoefficients& effective() const { return coef_; }

  static constexpr int kTableSize = 91;  // 0..180 deg, 2 deg apart
  static constexpr int kHeads = 16;
  static constexpr int kFlightSlots = 256;  // in-flight ring (2.56 s at 100 Hz)

 private:
  RomPlant(const SceneConfig& config, const liquid::LiquidProfile& liquid,
           const RomCoefficients& coefficients);
  void substep(double dt);
  void sample_sensor();
  Eigen::Isometry3d source_pose() const;

  SceneConfig config_;
  liquid::ContainerShape source_shape_, receiver_shape_;
  RomCoefficients coef_;
  double density_ = 1000.0;  // kg/m^3
  std::array<double, kTableSize> cap_{};
  std::array<std::array<double, kHeads>, kTableSize> above_{};  // volume above the lip at d_k
  double r_lip_ = 0.0, rim_z_ = 0.0;
  double v_ = 0.0, v_film_ = 0.0, q_ = 0.0;              // m^3, m^3, m^3/s
  std::array<double, kFlightSlots> flight_{};            // grams arriving at each future substep
  std::array<unsigned char, kFlightSlots> flight_in_{};  // 1: lands inside the receiver
  int slot_ = 0;
  double in_flight_g_ = 0.0, receiver_g_ = 0.0, spilled_g_ = 0.0, initial_g_ = 0.0;
  double receiver_capacity_g_ = 0.0;
  Eigen::Vector3d pivot_;
  double tilt_ = 0.0, t_ = 0.0, substep_s_ = 0.01;
  filters::ButterworthFilter<1> filter_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  double measured_g_ = 0.0;
};

// A PlantFactory over a coefficient table (unknown liquid name: error naming it).
PlantFactory rom_plant(RomTable table);

}  // namespace sai::sim::pour
