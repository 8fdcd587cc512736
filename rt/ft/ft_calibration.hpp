// Wrist F/T calibration and gravity compensation model (§3.2.5; static least squares after
// Kubus et al. [79]). In the sensor frame, at rest:
//   F = m g_s + F_bias,          T = c x (m g_s) + T_bias = -[g_s]x (m c) + T_bias,
// with g_s the gravity vector expressed in the sensor frame. Stacking poses gives two linear
// least-squares problems, in (m, F_bias) and in (m c, T_bias).
#pragma once

#include <filesystem>
#include <span>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::rt {

struct FtCalibration {
  double mass_kg = 0.0;
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();        // in the sensor frame
  Eigen::Vector3d force_bias = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d torque_bias = Eigen::Vector3d::Zero();  // Nm
  Eigen::Vector3d gravity_world{0.0, 0.0, -9.81};
  // Fit quality, filled by calibrate_ft.
  double force_rms = 0.0;
  double torque_rms = 0.0;
  int poses = 0;
};

// One static pose: the averaged wrench and the sensor orientation (sensor -> world).
struct FtPoseSample {
  Eigen::Matrix3d r_world_sensor = Eigen::Matrix3d::Identity();
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
};

// Needs >= 3 poses whose gravity directions span 3-D space (else a clear error).
Result<FtCalibration> calibrate_ft(std::span<const FtPoseSample> samples,
                                   const Eigen::Vector3d& gravity_world = {0.0, 0.0, -9.81});

Result<FtCalibration> load_ft_calibration(const std::filesystem::path& file);
Result<void> save_ft_calibration(const FtCalibration& cal, const std::filesystem::path& file);

}  // namespace sai::rt
