// LiquidTwin: the digital twin's held container with RRS-PL liquid in it (issue 16 §2), for the
// sim HAL backend (`sai-rt --hal sim --liquid water --container cup [--fill-g 250]`).
//
// * The container (the "source") is held by the gripper: its pose every substep is the arm's
//   end-effector pose (FK of the plant's true joint positions, as the servo loop drives them,
//   through SimArm's joint feed) times a fixed grasp transform chosen so that the container is
//   upright with its spout side (+x) pointing away from the arm base in the home pose.
// * A receiving container (a bowl by default) stands on the table (z = 0) under the spout.
// * The liquid runs in its own thread (`sai-liquid`, normal priority) at its own substep
//   (SolverParams::substep_s), paced to the wall clock: it never runs ahead of real time; when it
//   cannot keep up it falls behind and says so in realtime_factor() (simulated s per wall s over
//   the last second). Nothing else is slowed: the servo thread only publishes joint positions
//   (SimArm) and reads the held load (SimFtSensor), both through triple buffers, wait-free.
// * The wrist F/T sensor sees the container's own weight plus the force the liquid exerts on it:
//   sum over the particles in the container's cavity of m (g - a_i) (weight and sloshing; a
//   particle in free fall weighs nothing), averaged over the substeps of one sensor period,
//   acting at the contained liquid's centre of mass.
// * Ground truth in grams (source, receiver, spilled) for tests and reports.
// * `model = kRom` (sai-rt --liquid-model rom) replaces RRS-PL by the reduced-order pour model
//   (sim/pour/rom.hpp, coefficients from config/train/rom.yaml) in the same thread, pacing and
//   buffers, one ROM substep (10 ms) per sensor period: real time on any machine. The ROM sees
//   the cup's pose as a pivot (the cup axis at grasp height) and a tilt towards the receiver in
//   the vertical plane through the arm base and the cup (a sideways tilt is ignored); the wrist
//   sensor sees the container plus the liquid left in it (no sloshing).
// Promises: start()/stop() from one control thread; the accessors are lock-free from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"
#include "sim/liquid/container.hpp"
#include "sim/liquid/liquid_profile.hpp"
#include "sim/liquid/pbf_solver.hpp"
#include "sim/pour/rom.hpp"

namespace sai::sim {

enum class LiquidModel { kPbf, kRom };

struct LiquidTwinConfig {
  LiquidModel model = LiquidModel::kPbf;
  sim::pour::RomCoefficients rom;  // kRom: the liquid's fitted coefficients
  liquid::LiquidProfile liquid;
  liquid::ContainerSpec container;  // held (config/containers/cup.yaml)
  liquid::ContainerSpec receiver{"bowl", 0.09, 0.08, 0.003, 0.004, 0, 0, 0, 0, 0, 0, 0.2};
  double fill_g = 250.0;          // liquid in the held container at start
  liquid::SolverParams solver;    // substep, iterations, threads (default 2)
  double grasp_height = 0.055;    // tool point above the container bottom, m
  double receiver_ahead = 0.10;   // receiver centre ahead of the cup, m
  double sensor_period_s = 0.01;  // substeps averaged per held-load update
  std::uint64_t seed = 1;
};

struct LiquidTruth {
  double source_g = 0.0;
  double receiver_g = 0.0;
  double spilled_g = 0.0;  // neither in the source nor in the receiver (in flight included)
  double sim_time_s = 0.0;
};

class LiquidTwin {
 public:
  // `arm` and `sensor` must outlive the twin; the arm's current (home) pose fixes the grasp.
  static Result<std::unique_ptr<LiquidTwin>> create(const LiquidTwinConfig& config,
                                                    const robot::ArmModel& model, SimArm& arm,
                                                    const robot::FtSensorModel& mount,
                                                    SimFtSensor& sensor);
  ~LiquidTwin();
  LiquidTwin(const LiquidTwin&) = delete;
  LiquidTwin& operator=(const LiquidTwin&) = delete;

  // Starts / stops the liquid thread (stop() joins; also done by the destructor).
  Result<void> start();
  void stop();
  // Without the thread (tests): one substep with the latest joint feed.
  void step_once();

  double realtime_factor() const { return rtf_.load(std::memory_order_relaxed); }
  LiquidTruth truth() const;
  std::uint64_t substeps() const { return substeps_.load(std::memory_order_relaxed); }
  std::size_t particles() const { return solver_ ? solver_->size() : 0; }
  LiquidModel model() const { return config_.model; }
  double particle_g() const { return particle_g_; }
  // Container pose for joint positions q (world frame).
  Eigen::Isometry3d container_pose(std::span<const double> q) const;
  Eigen::Isometry3d receiver_pose() const { return receiver_pose_; }
  const Eigen::Isometry3d& grasp() const { return cup_in_ee_; }

 private:
  LiquidTwin(const LiquidTwinConfig& config, const robot::ArmModel& model, SimArm& arm,
             const robot::FtSensorModel& mount, SimFtSensor& sensor);
  void run();
  void substep_and_measure();
  void rom_substep();
  Result<void> create_rom(const Eigen::Isometry3d& cup);

  LiquidTwinConfig config_;
  const robot::ArmModel& model_;
  SimArm& arm_;
  robot::FtSensorModel mount_;
  SimFtSensor& sensor_;
  std::unique_ptr<liquid::ContainerShape> cup_shape_, receiver_shape_;
  std::unique_ptr<liquid::PbfSolver> solver_;
  std::unique_ptr<sim::pour::RomPlant> rom_;
  Eigen::Isometry3d pour_frame_ = Eigen::Isometry3d::Identity();  // x: towards the receiver
  double dt_ = 0.0;                                               // one substep, s
  int cup_id_ = 0, receiver_id_ = 0;
  Eigen::Isometry3d cup_in_ee_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d receiver_pose_ = Eigen::Isometry3d::Identity();
  double particle_g_ = 0.0;
  kinematics::ChainState fk_;
  JointFeed feed_{};
  std::vector<liquid::Vec3f> v_before_;  // by particle id
  Eigen::Vector3d force_sum_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment_sum_ = Eigen::Vector3d::Zero();  // sum of point x weight, for the com
  double weight_sum_ = 0.0;
  int averaged_ = 0;
  int per_update_ = 5;

  std::atomic<double> rtf_{0.0};
  std::atomic<std::uint64_t> substeps_{0};
  std::atomic<double> source_g_{0.0}, receiver_g_{0.0}, spilled_g_{0.0}, sim_time_{0.0};
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace sai::sim
