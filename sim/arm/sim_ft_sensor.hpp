// SimFtSensor: a wrist F/T sensor on a SimArm. Reports, in the sensor frame, the gravity wrench
// of a payload (mass, centre of mass in the sensor frame) plus a constant bias, an optional
// external wrench and seeded Gaussian noise with the SensONE's noise-free resolution at 100 Hz
// (Table 3.1: 0.15 N for Fx, Fy, Fz; 0.005 Nm for Mx, My; 0.002 Nm for Mz) as standard
// deviation. New samples appear at `rate_hz`; reads in between return kStale. Defaults are the
// paper's gripper (Table 3.2: 1435 g, centre of mass (-1.1, 0.8, 78.6) mm).
// A held load (a cup and its liquid, a test weight) adds a force given in the world frame acting
// at a point fixed in the sensor frame; it is handed over through a triple buffer, so one other
// thread (the twin's liquid thread) may set it while the servo thread reads the sensor.
#pragma once

#include <array>
#include <random>

#include <Eigen/Core>

#include "hal/arm.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/sim_arm.hpp"

namespace sai::sim {

// Force of a held load (world frame, N) acting at `point_sensor` (sensor frame, m).
struct HeldLoad {
  Eigen::Vector3d force_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_sensor = Eigen::Vector3d::Zero();
};

struct SimFtParams {
  double mass_kg = 1.435;
  Eigen::Vector3d com_m{-0.0011, 0.0008, 0.0786};
  Eigen::Vector3d force_bias{1.2, -0.8, 2.5};      // N
  Eigen::Vector3d torque_bias{0.03, -0.02, 0.01};  // Nm
  std::array<double, 3> force_noise_std{0.15, 0.15, 0.15};
  std::array<double, 3> torque_noise_std{0.005, 0.005, 0.002};
  double rate_hz = 100.0;
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};  // world frame, m/s^2
  std::uint64_t seed = 2;
};

class SimFtSensor : public hal::FtSensor {
 public:
  using Clock = std::function<std::int64_t()>;
  SimFtSensor(const SimArm& arm, const robot::ArmModel& model, robot::FtSensorModel mount,
              SimFtParams params, Clock clock = {});

  hal::HalStatus read(hal::WrenchSample& out) noexcept override;

  // External wrench acting on the payload, in the sensor frame (e.g. a contact).
  void set_external(const Eigen::Vector3d& force, const Eigen::Vector3d& torque);
  // The held load from now on (one writer thread; wait-free). E.g. a mass m at c:
  // set_held_load({m * gravity, c}).
  void set_held_load(const HeldLoad& load) noexcept { held_in_.write(load); }
  // Noise-free wrench the sensor would measure at joint positions q (for tests).
  void ideal_wrench(std::span<const double> q, Eigen::Vector3d& force,
                    Eigen::Vector3d& torque) const;
  const SimFtParams& params() const { return params_; }

 private:
  const SimArm& arm_;
  const robot::ArmModel& model_;
  robot::FtSensorModel mount_;
  SimFtParams params_;
  Clock clock_;
  std::int64_t period_ns_;
  std::int64_t next_sample_ns_ = 0;
  hal::WrenchSample last_{};
  Eigen::Vector3d ext_force_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d ext_torque_ = Eigen::Vector3d::Zero();
  realtime::TripleBuffer<HeldLoad> held_in_;
  HeldLoad held_{};
  mutable kinematics::ChainState fk_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

}  // namespace sai::sim
