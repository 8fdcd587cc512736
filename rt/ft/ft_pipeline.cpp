#include "rt/ft/ft_pipeline.hpp"

#include <cmath>

namespace sai::rt {

Result<FtPipeline> FtPipeline::create(const robot::FtSensorModel& mount, const FtCalibration& cal,
                                      int order, double sample_hz, double cutoff_hz) {
  auto design = filters::ButterworthDesign::lowpass(order, sample_hz, cutoff_hz);
  if (!design) return std::unexpected(design.error());
  WeightEstimatorOptions wo;
  wo.order = order;
  wo.sample_hz = sample_hz;
  wo.cutoff_hz = cutoff_hz;
  // The rate of change amplifies the noise left by the mass filter (Table 3.1's 0.15 N is 15 g):
  // its own low-pass sits an octave lower (0.5 Hz for the paper's 1 Hz), ~0.45 s of lag.
  wo.flow_order = order;
  wo.flow_cutoff_hz = 0.5 * cutoff_hz;
  wo.gravity_world = cal.gravity_world;
  auto weight = WeightEstimator::create(wo);
  if (!weight) return std::unexpected(weight.error());
  return FtPipeline(mount, cal, *design, std::move(*weight));
}

FtPipeline::FtPipeline(const robot::FtSensorModel& mount, const FtCalibration& cal,
                       const filters::ButterworthDesign& design, WeightEstimator weight)
    : mount_(mount), cal_(cal), filter_(design), weight_(std::move(weight)) {}

void FtPipeline::expected_at_rest(const Eigen::Matrix3d& r_world_sensor, Eigen::Vector3d& force,
                                  Eigen::Vector3d& torque) const {
  const Eigen::Vector3d weight = cal_.mass_kg * (r_world_sensor.transpose() * cal_.gravity_world);
  force = weight + cal_.force_bias;
  torque = cal_.com_m.cross(weight) + cal_.torque_bias;
}

bool FtPipeline::process(const hal::WrenchSample& raw, const kinematics::ChainState& fk) noexcept {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(raw.force[i]) || !std::isfinite(raw.torque[i])) return false;
  }
  const Eigen::Isometry3d sensor =
      fk.link[static_cast<std::size_t>(mount_.link)] * mount_.pose_in_link;
  Eigen::Vector3d f0;
  Eigen::Vector3d t0;
  expected_at_rest(sensor.linear(), f0, t0);
  for (int i = 0; i < 3; ++i) {
    compensated_[static_cast<std::size_t>(i)] = raw.force[i] - f0[i];
    compensated_[static_cast<std::size_t>(i + 3)] = raw.torque[i] - t0[i];
  }
  filtered_ = compensated_;
  if (!primed_) {
    filter_.reset_to(compensated_);
    primed_ = true;
  }
  filter_.apply(filtered_);
  weight_.process(Eigen::Vector3d(compensated_[0], compensated_[1], compensated_[2]),
                  sensor.linear());
  return true;
}

}  // namespace sai::rt
