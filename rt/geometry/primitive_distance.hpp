// Allocation-free signed distances between the primitive shapes of the planner path (issue 20
// §1): spheres and capsules (the robot's bodies: capsules, sphere sets, the peer arm) against
// spheres, capsules, boxes and cylinders (every obstacle shape of proto/sai/v1 and the robot's
// static boxes). No heap, no exceptions, no global state: safe on the planner thread.
//
// Promises (checked against fcl::distance in tests/unit/test_primitive_distance.cpp):
//  * separated pairs: the exact Euclidean distance and closest points (sphere/capsule pairs in
//    closed form; capsule-box and capsule-cylinder by golden-section search of the obstacle's
//    signed distance function along the capsule's core segment, which is convex, to 1e-12 m);
//  * penetrating pairs: -(depth), where depth = r - sdf_B(core point) at the core point deepest
//    in B (sphere-swept shapes: the exact penetration depth for sphere/capsule obstacles and for
//    spheres in boxes and cylinders; for a capsule core crossing a box or cylinder this is the
//    depth of its deepest core point, not EPA's minimum translation);
//  * witness points pa on a and pb on b with pa - pb = d * n, n the unit direction in which
//    moving a increases d (the gradient of d with respect to a's position).
// At least one of the two shapes must be a sphere or capsule (supported()); box-box,
// box-cylinder and cylinder-cylinder are not on the planner path and return false there.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace sai::rt::geometry {

enum class Kind : std::uint8_t { kSphere = 0, kCapsule, kBox, kCylinder };

// A primitive in its local frame: capsules and cylinders along local z, centred; boxes centred.
struct Primitive {
  Kind kind = Kind::kSphere;
  double radius = 0.0;                             // sphere, capsule, cylinder
  double half_length = 0.0;                        // capsule core / cylinder, along z
  Eigen::Vector3d half = Eigen::Vector3d::Zero();  // box half edge lengths

  static Primitive sphere(double r) noexcept { return {Kind::kSphere, r, 0.0, {0, 0, 0}}; }
  // length: of the core segment (capsule) or of the cylinder.
  static Primitive capsule(double r, double length) noexcept {
    return {Kind::kCapsule, r, 0.5 * length, {0, 0, 0}};
  }
  static Primitive cylinder(double r, double length) noexcept {
    return {Kind::kCylinder, r, 0.5 * length, {0, 0, 0}};
  }
  // Full edge lengths.
  static Primitive box(double x, double y, double z) noexcept {
    return {Kind::kBox, 0.0, 0.0, {0.5 * x, 0.5 * y, 0.5 * z}};
  }
  bool swept() const noexcept { return kind == Kind::kSphere || kind == Kind::kCapsule; }
  // Radius of the smallest sphere about the local origin that contains the shape.
  double bounding_radius() const noexcept;
};

bool supported(const Primitive& a, const Primitive& b) noexcept;

// Signed distance (m) between a at pose ta and b at pose tb; see the promises above. Returns
// -1 with pa, pb at the two origins if the pair is not supported() (conservative: a collision).
double signed_distance(const Primitive& a, const Eigen::Isometry3d& ta, const Primitive& b,
                       const Eigen::Isometry3d& tb, Eigen::Vector3d& pa,
                       Eigen::Vector3d& pb) noexcept;

// Building blocks (exposed for tests).
// Closest points of segments [p1, q1] and [p2, q2] (either may be a point): parameters s, t.
void closest_segment_segment(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                             const Eigen::Vector3d& p2, const Eigen::Vector3d& q2, double& s,
                             double& t) noexcept;
// Signed distance of point p to b (in b's local frame), its closest boundary point c and the
// outward unit normal n (p = c + sd * n).
double point_sdf(const Primitive& b, const Eigen::Vector3d& p, Eigen::Vector3d& c,
                 Eigen::Vector3d& n) noexcept;

}  // namespace sai::rt::geometry
