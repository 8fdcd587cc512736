// Self-collision of one arm (issue 20 §3; §7.1 of the dissertation lists it as future work): the
// pairs of the arm's collision bodies (capsules, or the sphere set) on non-adjacent links that
// robot::SelfCollision::checks (not the same or adjacent links, not a `skip` pair of the robot
// YAML's `self_collision:`) must keep `margin_m` apart. ConstraintScreen screens them into the
// horizon like obstacles (one constraint threshold per pair: margin_m + inner_margin), PlanCheck
// checks every pair at every sample. Allocation: only make_self_pairs.
#pragma once

#include <span>
#include <vector>

#include "rt/nmpc/collision_world.hpp"

namespace sai::rt::nmpc {

// Two bodies (indices into the body list), a < b.
struct SelfPair {
  int a = 0;
  int b = 0;
};

// Every checked pair of `bodies` (empty when the arm has no `self_collision:` section).
std::vector<SelfPair> make_self_pairs(const robot::ArmModel& arm,
                                      std::span<const CapsuleGeom> bodies);

// Signed distance between bodies a and b placed by fk, witness points pa (on a), pb (on b).
inline double self_distance(const kinematics::ChainState& fk, const CapsuleGeom& a,
                            const CapsuleGeom& b, Eigen::Vector3d& pa,
                            Eigen::Vector3d& pb) noexcept {
  return signed_distance(a.shape.get(), capsule_pose(fk, a), b.shape.get(), capsule_pose(fk, b), pa,
                         pb);
}

// Minimum signed distance over `pairs` at fk (+inf without pairs). Pairs whose bounding spheres
// are already more than `exact_below` apart count with that bound instead of an exact query.
double min_self_distance(const kinematics::ChainState& fk, std::span<const CapsuleGeom> bodies,
                         std::span<const SelfPair> pairs, double exact_below) noexcept;

}  // namespace sai::rt::nmpc
