// PbfSolver: a deterministic CPU Position Based Fluids solver (Macklin & Mueller 2013; the
// dissertation's Algorithm 1, eq. 2.70-2.83) for cup-scale liquids.
//
// One substep: external forces and damping -> predict -> sort particles by grid cell (row-major
// cell order, stable radix sort) and build neighbour lists once (uniform grid, cell = h; the
// lists serve every iteration and the velocity passes) -> `iterations` Jacobi
// iterations of {density (poly6), lambda with CFM relaxation (eq. 2.76), position correction with
// the s_corr tensile term (eq. 2.78-2.79, spiky gradient), collision with the moving containers,
// the table plane and the world box} -> velocity update -> XSPH viscosity, vorticity confinement,
// cohesion, adhesion and wall drag.
//
// Promises:
//  * Deterministic: for the same inputs the results are bit-identical for any thread count.
//    Every parallel loop computes one particle's values from data of the previous phase only,
//    neighbours are visited in a fixed order (cell order, then particle order), and the only
//    reductions (bounding box) are min/max, which do not depend on order.
//  * Particles are never created or removed; add_particles() order is kept up to the spatial
//    sort (particles are re-ordered by cell every substep).
//  * No tunnelling: collision with a container is continuous in the container's moving frame:
//    the particle's motion from its start position (in the container's previous pose) to its
//    candidate position (in the current pose) is marched in steps of at most half a particle
//    radius against the container's signed distance, and the first contact is resolved on the
//    side the particle came from. Speeds are capped at max_speed so that one substep's motion
//    stays below the walls' effective thickness (wall + one particle diameter).
//  * Scale: all tunables are dimensionless or SI (docs/liquids.md); defaults are cup scale
//    (rest distance 5 mm, h = 2 rest distances, 2 ms substeps, 4 iterations).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "sim/liquid/container.hpp"
#include "sim/liquid/liquid_profile.hpp"

namespace sai::sim::liquid {

struct Vec3f {
  float x = 0.0f;
  float y = 0.0f;
  float z = 0.0f;
};

struct SolverParams {
  double rest_distance = 0.005;  // m, particle spacing at rest density (cup scale: 4-6 mm)
  double kernel_ratio = 2.0;     // h / rest_distance
  int iterations = 4;            // solver iterations per substep
  double substep_s = 0.002;      // s
  double cfm_relaxation = 0.01;  // epsilon of eq. 2.76 relative to the rest-state denominator
  double scorr_dq = 0.2;         // delta q of eq. 2.79 in units of h
  double gravity = -9.81;        // m/s^2 along world z
  double max_speed = 2.0;        // m/s cap (keeps a substep's motion below the wall thickness)
  bool table = true;             // infinite table plane at table_z
  double table_z = 0.0;
  double table_friction = 0.5;
  double world_half_extent = 0.5;  // m, invisible walls at |x|, |y| <= this, z <= table_z + 1
  int threads = 1;
};

class PbfSolver {
 public:
  static constexpr int kMaxNeighbours = 96;  // a multiple of 8 (the kernels' lanes)

  PbfSolver(const SolverParams& params, const LiquidProfile& liquid);

  // Containers are referenced, not copied: `shape` must outlive the solver.
  int add_container(const ContainerShape* shape, const Eigen::Isometry3d& pose);
  // Pose the container will have at the end of the next substep (default: unchanged).
  void set_container_pose(int id, const Eigen::Isometry3d& pose);
  Eigen::Isometry3d container_pose(int id) const;
  const ContainerShape& container(int id) const {
    return *containers_[static_cast<size_t>(id)].shape;
  }
  int num_containers() const { return static_cast<int>(containers_.size()); }

  void add_particles(std::span<const Vec3f> positions);
  void substep();

  std::size_t size() const { return x_.size(); }
  const std::vector<Vec3f>& positions() const { return x_; }
  const std::vector<Vec3f>& velocities() const { return v_; }
  // Stable particle identity (index in add_particles order) of each current slot.
  const std::vector<std::uint32_t>& ids() const { return id_; }
  // rho/rho0 per particle from the last substep's final density pass (before velocity update).
  const std::vector<float>& density_ratio() const { return density_; }
  const std::vector<int>& neighbour_counts() const { return nb_count_; }
  double time() const { return time_; }
  const SolverParams& params() const { return params_; }
  const LiquidProfile& liquid() const { return liquid_; }
  void set_liquid(const LiquidProfile& liquid);
  double particle_radius() const { return radius_; }
  double kernel_radius() const { return h_; }
  // Mass one particle stands for (rest density x rest_distance^3), kg.
  double particle_mass() const;
  // Local (container-frame) position of world point p for container id.
  Vec3f to_local(int id, const Vec3f& p) const;

 private:
  struct Solid {
    const ContainerShape* shape = nullptr;
    float r_prev[9], t_prev[3];
    float r_cur[9], t_cur[3];
  };

  void sort_and_find_neighbours();
  void solve_iteration();
  // q0s: x0 in each container's previous pose (start_local_ of this particle).
  void collide(Vec3f& p, const Vec3f& x0, const Vec3f* q0s) const;
  void post_velocity();

  SolverParams params_;
  LiquidProfile liquid_;
  float h_, h2_, radius_;
  float poly6_, spiky_, vol_, inv_dref_, eps_, w_dq_;
  double time_ = 0.0;
  std::vector<Solid> containers_;

  std::vector<Vec3f> x_, xp_, v_, tmp_a_, tmp_b_, omega_;
  std::vector<Vec3f> start_local_;  // particles x containers, per substep
  std::vector<float> lambda_, density_;
  // Per pair (stride kMaxNeighbours), from one iteration's lambda pass for its correction pass.
  std::vector<float> pair_gx_, pair_gy_, pair_gz_, pair_scorr_;
  std::vector<int> nb_count_, nb_;
  std::vector<float> inv_rho_, omega_norm_, px_, py_, pz_;
  // Grid (sort_and_find_neighbours): per particle its cell; per occupied cell its key, first
  // particle and the particle ranges of its 9 neighbour rows.
  std::vector<std::uint32_t> cell_of_, cell_start_, row_range_, perm_, perm_tmp_, id_, id_tmp_;
  std::vector<std::uint64_t> cell_key_, sort_key_, key_tmp_;
};

}  // namespace sai::sim::liquid
