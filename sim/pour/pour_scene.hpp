// PourScene: the RRS-PL pouring scene. A source container (held at a grasp pivot, tilted about
// world +y so that its local +x side - the spout side - goes down) is filled with liquid; a
// receiving container stands on the table (an instrumented tray); a PBF solver moves the
// liquid. Mass per container and spilled mass are counted exactly in particles
// (initial = source + receiver + spilled at every instant; "spilled" includes liquid in flight);
// the receiving side is also weighed as a force sensor would: true weight + Gaussian noise at
// sensor_rate_hz, then the shared Butterworth low-pass (paper: order 2, 1 Hz at 100 Hz).
//
// Source pose (docs/pouring.md): pivot position p and tilt theta give
//   T_source = Trans(p) * RotY(theta) * Trans(0, 0, -grasp_height)
// i.e. the container's frame is moved along a scripted path (tilt profile or the environment's
// action handler); with `arm_model` set, that pose is the Jaco2 end effector's, and the scene
// reports the arm's joint positions that reach it (damped least squares on the shared chain).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "shared/filters/butterworth.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/liquid/pbf_solver.hpp"

namespace sai::sim::pour {

// One motion of the source, as both pouring plants (PourScene, RomPlant) advance it: `duration`
// cut into substeps of `dt` (at least one), pivot and tilt moved linearly from their current
// values to the targets, `substep()` called after each increment.
template <class Substep>
void interpolate_motion(double duration, double dt, Eigen::Vector3d& pivot, double& tilt,
                        const Eigen::Vector3d& to_pivot, double to_tilt, Substep&& substep) {
  const int steps = std::max(1, static_cast<int>(std::lround(duration / dt)));
  const Eigen::Vector3d p0 = pivot;
  const double a0 = tilt;
  for (int k = 1; k <= steps; ++k) {
    const double s = static_cast<double>(k) / steps;
    pivot = p0 + s * (to_pivot - p0);
    tilt = a0 + s * (to_tilt - a0);
    substep();
  }
}

struct SceneConfig {
  liquid::SolverParams solver;
  liquid::ContainerSpec source;
  liquid::ContainerSpec receiver{"bowl", 0.09, 0.08, 0.003, 0.004, 0, 0, 0, 0, 0, 0, 0.2};
  double fill_ml = 250.0;                              // liquid volume in the source at start
  int particles = 0;                                   // > 0 overrides fill_ml / rest_distance^3
  double grasp_height = 0.055;                         // pivot height in the source frame, m
  Eigen::Vector3d pivot{0.0, 0.0, 0.17};               // initial pivot position (world)
  Eigen::Vector3d receiver_position{0.045, 0.0, 0.0};  // receiver base centre on the table
  double sensor_rate_hz = 100.0;
  double sensor_noise_n = 0.15;  // SensONE force resolution (Table 3.1) as noise std
  int filter_order = 2;
  double filter_cutoff_hz = 1.0;
  std::uint64_t seed = 1;
  // Optional: the arm holding the source (e.g. config/robots/jaco2.yaml, arm 0).
  const robot::ArmModel* arm_model = nullptr;
};

struct MassCounts {
  int source = 0;
  int receiver = 0;
  int spilled = 0;
};

struct MassSample {
  double t = 0.0;
  double tilt_rad = 0.0;
  double source_g = 0.0;
  double receiver_g = 0.0;
  double spilled_g = 0.0;
  double measured_g = 0.0;  // receiver weight as the filtered sensor reports it
};

class PourScene {
 public:
  static Result<std::unique_ptr<PourScene>> create(const SceneConfig& config,
                                                   const liquid::LiquidProfile& liquid);

  // Advance by `duration` (rounded to whole substeps), moving the source linearly from its
  // current pivot/tilt to the given ones.
  void advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad);

  MassCounts counts() const;
  double grams(int particles) const { return particles * particle_g_; }
  double measured_receiver_g() const { return measured_g_; }
  double time() const { return solver_.time(); }
  double tilt() const { return tilt_; }
  const Eigen::Vector3d& pivot() const { return pivot_; }
  Eigen::Isometry3d source_pose() const { return source_pose_for(pivot_, tilt_); }
  Eigen::Isometry3d source_pose_for(const Eigen::Vector3d& pivot, double tilt) const;
  Eigen::Isometry3d receiver_pose() const { return receiver_pose_; }
  const liquid::PbfSolver& solver() const { return solver_; }
  liquid::PbfSolver& solver() { return solver_; }
  const liquid::ContainerShape& source_shape() const { return *source_shape_; }
  const liquid::ContainerShape& receiver_shape() const { return *receiver_shape_; }
  const SceneConfig& config() const { return config_; }
  int initial_particles() const { return initial_; }
  // True if the source container's solid touches the receiver's (Algorithm 5's Coll).
  bool containers_collide() const;
  const std::vector<MassSample>& history() const { return history_; }
  // Joint positions of the arm that hold the source at its current pose (empty without arm).
  const std::vector<double>& arm_joints() const { return arm_q_; }
  double arm_tracking_error_m() const { return arm_err_; }

 private:
  PourScene(const SceneConfig& config, const liquid::LiquidProfile& liquid,
            const filters::ButterworthDesign& design);
  void sample_sensor();
  void track_arm();

  SceneConfig config_;
  std::unique_ptr<liquid::ContainerShape> source_shape_, receiver_shape_;
  liquid::PbfSolver solver_;
  int src_id_ = 0, recv_id_ = 0;
  Eigen::Isometry3d receiver_pose_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d pivot_;
  double tilt_ = 0.0;
  double particle_g_ = 0.0;
  int initial_ = 0;
  filters::ButterworthFilter<1> filter_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  double next_sample_t_ = 0.0;
  double measured_g_ = 0.0;
  std::vector<MassSample> history_;
  std::vector<double> arm_q_;
  double arm_err_ = 0.0;
};

// Lattice positions filling `volume` (or `count` if > 0) of the cavity of `shape` at `pose`,
// bottom up, with a seeded jitter of 1 % of the spacing. Error if it does not fit.
Result<std::vector<liquid::Vec3f>> fill_container(const liquid::ContainerShape& shape,
                                                  const Eigen::Isometry3d& pose, double spacing,
                                                  int count, std::uint64_t seed);

}  // namespace sai::sim::pour
