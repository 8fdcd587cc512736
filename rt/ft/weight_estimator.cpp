#include "rt/ft/weight_estimator.hpp"

#include <cmath>
#include <string>

namespace sai::rt {

Result<WeightEstimator> WeightEstimator::create(const WeightEstimatorOptions& options) {
  const double g = options.gravity_world.norm();
  if (!std::isfinite(g) || g < 1e-6) {
    return make_error(ErrorCode::kInvalidArgument,
                      "weight estimator: gravity vector must be finite and non-zero (norm " +
                          std::to_string(g) + ")");
  }
  auto mass =
      filters::ButterworthDesign::lowpass(options.order, options.sample_hz, options.cutoff_hz);
  if (!mass) {
    return make_error(mass.error().code, "weight estimator: mass filter: " + mass.error().message);
  }
  auto flow = filters::ButterworthDesign::lowpass(options.flow_order, options.sample_hz,
                                                  options.flow_cutoff_hz);
  if (!flow) {
    return make_error(flow.error().code, "weight estimator: flow filter: " + flow.error().message);
  }
  return WeightEstimator(options, *mass, *flow);
}

WeightEstimator::WeightEstimator(const WeightEstimatorOptions& options,
                                 const filters::ButterworthDesign& mass,
                                 const filters::ButterworthDesign& flow)
    : options_(options),
      g_hat_(options.gravity_world.normalized()),
      g_norm_(options.gravity_world.norm()),
      mass_filter_(mass),
      flow_filter_(flow) {}

bool WeightEstimator::process(const Eigen::Vector3d& force_compensated,
                              const Eigen::Matrix3d& r_world_sensor) noexcept {
  if (!force_compensated.allFinite() || !r_world_sensor.allFinite()) return false;
  // The extra load pulls along gravity: its world-frame force projected on g_hat is m |g|.
  const double m_raw = (r_world_sensor * force_compensated).dot(g_hat_) / g_norm_;
  if (!primed_) {
    mass_filter_.reset_to({m_raw});
    flow_filter_.reset_to({0.0});
    mass_kg_ = m_raw;
    primed_ = true;
  }
  const double prev = mass_kg_;
  mass_kg_ = mass_filter_.apply_channel(0, m_raw);
  const double rate_gps = (mass_kg_ - prev) * 1e3 * options_.sample_hz;
  est_.valid = true;
  est_.held_g = (mass_kg_ - tare_kg_) * 1e3;
  est_.tare_g = tare_kg_ * 1e3;
  est_.flow_gps = flow_filter_.apply_channel(0, rate_gps);
  return true;
}

bool WeightEstimator::tare() noexcept {
  if (!primed_) return false;
  tare_kg_ = mass_kg_;
  est_.held_g = 0.0;
  est_.tare_g = tare_kg_ * 1e3;
  return true;
}

void WeightEstimator::reset() noexcept {
  primed_ = false;
  mass_filter_.reset();
  flow_filter_.reset();
  mass_kg_ = 0.0;
  tare_kg_ = 0.0;
  est_ = {};
}

}  // namespace sai::rt
