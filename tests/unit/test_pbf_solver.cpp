// PBF solver: a resting column settles to rest density within 1 % and stays at rest for 10 s
// of simulated time; results are bit-identical for 1 and 2 threads (issue 6 §5).
#include <cmath>
#include <cstring>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/liquid/pbf_solver.hpp"
#include "sim/pour/pour_scene.hpp"

namespace {

using namespace sai::sim;

struct ColumnStats {
  double interior_density = 0;  // mean rho/rho0 of particles with a full neighbourhood
  int interior = 0;
  double max_speed = 0;
  double com_z = 0;
  int outside = 0;  // particles not in the cavity
};

ColumnStats stats(const liquid::PbfSolver& s, const liquid::ContainerShape& shape) {
  ColumnStats c;
  const auto& x = s.positions();
  const auto& v = s.velocities();
  const auto& rho = s.density_ratio();
  const auto& nb = s.neighbour_counts();
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (nb[i] >= 24) {
      c.interior_density += rho[i];
      ++c.interior;
    }
    c.max_speed = std::max(c.max_speed,
                           std::sqrt(double(v[i].x * v[i].x + v[i].y * v[i].y + v[i].z * v[i].z)));
    c.com_z += x[i].z;
    const auto q = s.to_local(0, x[i]);
    if (!shape.in_cavity(q.x, q.y, q.z)) ++c.outside;
  }
  c.interior_density /= std::max(1, c.interior);
  c.com_z /= static_cast<double>(x.size());
  return c;
}

TEST(PbfSolver, RestingColumnSettlesToRestDensityAndStaysStable) {
  liquid::LiquidProfile water;  // defaults: water-like
  water.xsph_viscosity = 0.02;
  liquid::SolverParams p;  // cup-scale defaults: 5 mm, h = 10 mm, 2 ms, 4 iterations
  p.table = false;
  liquid::ContainerSpec spec;
  spec.inner_diameter = 0.05;
  spec.depth = 0.08;
  liquid::ContainerShape shape(spec);
  liquid::PbfSolver s(p, water);
  s.add_container(&shape, Eigen::Isometry3d::Identity());
  auto pts = pour::fill_container(shape, Eigen::Isometry3d::Identity(), p.rest_distance, 500, 3);
  ASSERT_TRUE(pts.has_value());
  s.add_particles(*pts);
  for (int k = 0; k < 1000; ++k) s.substep();  // 2 s to settle
  const ColumnStats a = stats(s, shape);
  for (int k = 0; k < 4000; ++k) s.substep();  // 8 s more: 10 s in all
  const ColumnStats b = stats(s, shape);
  std::printf("t=2 s: interior %d, rho/rho0 %.4f, vmax %.4f m/s, com %.5f m\n", a.interior,
              a.interior_density, a.max_speed, a.com_z);
  std::printf("t=10 s: interior %d, rho/rho0 %.4f, vmax %.4f m/s, com %.5f m\n", b.interior,
              b.interior_density, b.max_speed, b.com_z);
  EXPECT_GT(a.interior, 50);
  EXPECT_NEAR(a.interior_density, 1.0, 0.01);
  EXPECT_NEAR(b.interior_density, 1.0, 0.01);
  EXPECT_LT(b.max_speed, 0.05);          // at rest: no explosion
  EXPECT_NEAR(b.com_z, a.com_z, 0.001);  // no drift (1 mm)
  EXPECT_EQ(b.outside, 0);
}

// A sloshing cup (tilted back and forth) for 0.4 s; positions compared bit for bit.
std::vector<liquid::Vec3f> slosh(int threads) {
  liquid::LiquidProfile water;
  water.vorticity = 0.05;
  water.cohesion = 0.05;
  water.adhesion = 0.1;
  water.wall_drag = 0.05;
  liquid::SolverParams p;
  p.threads = threads;
  liquid::ContainerSpec spec;
  liquid::ContainerShape shape(spec);
  liquid::PbfSolver s(p, water);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, 0.05);
  s.add_container(&shape, pose);
  auto pts = pour::fill_container(shape, pose, p.rest_distance, 700, 11);
  s.add_particles(*pts);
  for (int k = 0; k < 200; ++k) {
    Eigen::Isometry3d q = pose;
    q.rotate(Eigen::AngleAxisd(0.6 * std::sin(k * 0.05), Eigen::Vector3d::UnitY()));
    s.set_container_pose(0, q);
    s.substep();
  }
  return s.positions();
}

TEST(PbfSolver, BitIdenticalForOneAndTwoThreads) {
  const auto a = slosh(1);
  const auto b = slosh(2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(liquid::Vec3f)), 0);
  const auto c = slosh(1);
  EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(liquid::Vec3f)), 0);
}

}  // namespace
