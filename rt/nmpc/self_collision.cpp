#include "rt/nmpc/self_collision.hpp"

#include <algorithm>
#include <limits>

namespace sai::rt::nmpc {

std::vector<SelfPair> make_self_pairs(const robot::ArmModel& arm,
                                      std::span<const CapsuleGeom> bodies) {
  std::vector<SelfPair> out;
  const int n = static_cast<int>(bodies.size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      if (arm.self_collision.checks(bodies[static_cast<std::size_t>(a)].link,
                                    bodies[static_cast<std::size_t>(b)].link)) {
        out.push_back(SelfPair{a, b});
      }
    }
  }
  return out;
}

double min_self_distance(const kinematics::ChainState& fk, std::span<const CapsuleGeom> bodies,
                         std::span<const SelfPair> pairs, double exact_below) noexcept {
  double smin = std::numeric_limits<double>::infinity();
  Eigen::Vector3d pa = Eigen::Vector3d::Zero();
  Eigen::Vector3d pb = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) {
    const auto& a = bodies[static_cast<std::size_t>(p.a)];
    const auto& b = bodies[static_cast<std::size_t>(p.b)];
    const double bound =
        sphere_bound(a.shape.get(), capsule_pose(fk, a), b.shape.get(), capsule_pose(fk, b));
    if (bound > exact_below) {
      smin = std::min(smin, bound);
      continue;
    }
    smin = std::min(smin, self_distance(fk, a, b, pa, pb));
  }
  return smin;
}

}  // namespace sai::rt::nmpc
