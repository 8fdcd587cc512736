// WeightEstimator: the mass held at the wrist beyond the calibrated payload (issue 16 §1), from
// the gravity-compensated wrench of FtPipeline and the sensor orientation from FK.
//
// Per F/T sample (sample rate of the pipeline's filter design):
//   F_w   = R_world_sensor * F_compensated           (the extra load's force, world frame)
//   m_raw = (F_w . g_hat) / |g|                       (kg; the whole force vector along gravity,
//                                                       so the estimate holds at any tilt)
//   mass  = Butterworth(m_raw)                        (the pipeline's order / cut-off)
//   held  = mass - tare;  flow = Butterworth_flow(d mass / dt)
// The projection is done before the low-pass on purpose: filtering the sensor-frame wrench and
// rotating the lagging result with the current orientation would turn every tilt of the cup
// into a false mass change; for a constant orientation both orders give the same numbers.
// `flow_gps` is the rate of change of the held mass (negative while the held cup pours out).
// tare() takes the current filtered mass as the new zero (held_g reads 0 after it).
// process() is noexcept, allocation-free and O(filter order): it runs on the servo thread.
#pragma once

#include <Eigen/Core>

#include "shared/error.hpp"
#include "shared/filters/butterworth.hpp"

namespace sai::rt {

struct WeightEstimate {
  bool valid = false;     // a sample was processed since construction / reset
  double held_g = 0.0;    // mass beyond the calibrated payload minus the tare, g
  double tare_g = 0.0;    // the tare in force, g
  double flow_gps = 0.0;  // d held_g / dt, filtered, g/s
};

struct WeightEstimatorOptions {
  int order = 2;  // low-pass on the mass (paper's F/T filter: order 2, 1 Hz)
  double sample_hz = 100.0;
  double cutoff_hz = 1.0;
  int flow_order = 2;           // low-pass on the rate of change (FtPipeline: half the
  double flow_cutoff_hz = 0.5;  // mass filter's cut-off)
  Eigen::Vector3d gravity_world{0.0, 0.0, -9.81};
};

class WeightEstimator {
 public:
  // Errors for a bad filter design (order, rates) or a zero / non-finite gravity vector.
  static Result<WeightEstimator> create(const WeightEstimatorOptions& options);

  // `force_compensated`: the sensor-frame force after bias and payload compensation
  // (FtPipeline::compensated()); `r_world_sensor`: the sensor's orientation at the sample.
  // Returns false (and keeps the previous estimate) for non-finite input.
  bool process(const Eigen::Vector3d& force_compensated,
               const Eigen::Matrix3d& r_world_sensor) noexcept;
  // The current filtered mass becomes the zero of held_g. False before the first sample.
  bool tare() noexcept;
  void clear_tare() noexcept { tare_kg_ = 0.0; }
  void reset() noexcept;

  const WeightEstimate& estimate() const { return est_; }
  double mass_g() const { return mass_kg_ * 1e3; }  // filtered, before the tare
  const WeightEstimatorOptions& options() const { return options_; }

 private:
  WeightEstimator(const WeightEstimatorOptions& options, const filters::ButterworthDesign& mass,
                  const filters::ButterworthDesign& flow);

  WeightEstimatorOptions options_;
  Eigen::Vector3d g_hat_;
  double g_norm_;
  filters::ButterworthFilter<1> mass_filter_;
  filters::ButterworthFilter<1> flow_filter_;
  bool primed_ = false;
  double mass_kg_ = 0.0;
  double tare_kg_ = 0.0;
  WeightEstimate est_{};
};

}  // namespace sai::rt
