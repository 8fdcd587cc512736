// F/T pipeline of the servo loop: raw wrist wrench -> bias and gravity compensation from the
// calibrated bias, payload mass and centre of mass (§3.2.5) -> Butterworth low-pass (§3.2.3;
// paper: order 2, 1 Hz cut-off at 100 Hz). Runs once per new sensor sample, allocation-free.
// The result is the external wrench acting on the payload, in the sensor frame. Each accepted
// sample also feeds the held-mass estimator (weight_estimator.hpp; same filter design), which
// uses the sensor orientation from the same FK.
#pragma once

#include <array>

#include "hal/types.hpp"
#include "rt/ft/ft_calibration.hpp"
#include "rt/ft/weight_estimator.hpp"
#include "shared/filters/butterworth.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

using Wrench6 = std::array<double, 6>;  // Fx Fy Fz Mx My Mz

class FtPipeline {
 public:
  static Result<FtPipeline> create(const robot::FtSensorModel& mount, const FtCalibration& cal,
                                   int order, double sample_hz, double cutoff_hz);

  // `fk` holds the arm's link frames at the sample's joint positions. Returns false (and keeps
  // the previous output) when the sample is not finite.
  bool process(const hal::WrenchSample& raw, const kinematics::ChainState& fk) noexcept;

  const Wrench6& compensated() const { return compensated_; }  // before the filter
  const Wrench6& filtered() const { return filtered_; }
  const FtCalibration& calibration() const { return cal_; }
  const robot::FtSensorModel& mount() const { return mount_; }
  // Held mass beyond the calibrated payload, tare and flow (issue 16 §1).
  const WeightEstimate& weight() const { return weight_.estimate(); }
  bool tare() noexcept { return weight_.tare(); }

  // Gravity wrench of the calibrated payload at sensor orientation R (sensor -> world), plus
  // the biases: what the sensor reads with no external load.
  void expected_at_rest(const Eigen::Matrix3d& r_world_sensor, Eigen::Vector3d& force,
                        Eigen::Vector3d& torque) const;

 private:
  FtPipeline(const robot::FtSensorModel& mount, const FtCalibration& cal,
             const filters::ButterworthDesign& design, WeightEstimator weight);

  robot::FtSensorModel mount_;
  FtCalibration cal_;
  filters::ButterworthFilter<6> filter_;
  WeightEstimator weight_;
  bool primed_ = false;
  Wrench6 compensated_{};
  Wrench6 filtered_{};
};

}  // namespace sai::rt
