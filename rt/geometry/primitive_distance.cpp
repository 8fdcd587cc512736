#include "rt/geometry/primitive_distance.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt::geometry {

namespace {

constexpr double kTiny = 1e-300;       // squared lengths below this: a point
constexpr int kGoldenIterations = 64;  // bracket 0.618^64 < 1e-13 of the segment

inline double clamp01(double x) noexcept { return std::clamp(x, 0.0, 1.0); }

// Core segment of a swept primitive in the world frame.
inline void core(const Primitive& p, const Eigen::Isometry3d& t, Eigen::Vector3d& p0,
                 Eigen::Vector3d& p1) noexcept {
  const double h = p.kind == Kind::kCapsule ? p.half_length : 0.0;
  const Eigen::Vector3d z = t.linear().col(2) * h;
  p0 = t.translation() - z;
  p1 = t.translation() + z;
}

// A unit vector for coincident witness points: the direction between the origins, else +z.
inline Eigen::Vector3d fallback_normal(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d d = from - to;
  const double n = d.norm();
  return n > 1e-12 ? Eigen::Vector3d(d / n) : Eigen::Vector3d::UnitZ();
}

double swept_swept(const Primitive& a, const Eigen::Isometry3d& ta, const Primitive& b,
                   const Eigen::Isometry3d& tb, Eigen::Vector3d& pa, Eigen::Vector3d& pb) {
  Eigen::Vector3d a0;
  Eigen::Vector3d a1;
  Eigen::Vector3d b0;
  Eigen::Vector3d b1;
  core(a, ta, a0, a1);
  core(b, tb, b0, b1);
  double s = 0.0;
  double t = 0.0;
  closest_segment_segment(a0, a1, b0, b1, s, t);
  const Eigen::Vector3d ca = a0 + s * (a1 - a0);
  const Eigen::Vector3d cb = b0 + t * (b1 - b0);
  const Eigen::Vector3d diff = ca - cb;
  const double dist = diff.norm();
  const Eigen::Vector3d n = dist > 1e-12 ? Eigen::Vector3d(diff / dist)
                                         : fallback_normal(ta.translation(), tb.translation());
  pa = ca - a.radius * n;
  pb = cb + b.radius * n;
  return dist - a.radius - b.radius;
}

// Swept a against box / cylinder b: minimum of b's (convex) SDF along a's core segment.
double swept_solid(const Primitive& a, const Eigen::Isometry3d& ta, const Primitive& b,
                   const Eigen::Isometry3d& tb, Eigen::Vector3d& pa, Eigen::Vector3d& pb) {
  Eigen::Vector3d a0;
  Eigen::Vector3d a1;
  core(a, ta, a0, a1);
  const Eigen::Matrix3d rt = tb.linear().transpose();
  const Eigen::Vector3d l0 = rt * (a0 - tb.translation());
  const Eigen::Vector3d ld = rt * (a1 - a0);
  Eigen::Vector3d c;
  Eigen::Vector3d n;
  auto f = [&](double t) { return point_sdf(b, l0 + t * ld, c, n); };
  double best_t = 0.0;
  if (ld.squaredNorm() > kTiny) {
    constexpr double g = 0.6180339887498949;
    double lo = 0.0;
    double hi = 1.0;
    double x1 = hi - g * (hi - lo);
    double x2 = lo + g * (hi - lo);
    double f1 = f(x1);
    double f2 = f(x2);
    for (int it = 0; it < kGoldenIterations; ++it) {
      if (f1 <= f2) {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - g * (hi - lo);
        f1 = f(x1);
      } else {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + g * (hi - lo);
        f2 = f(x2);
      }
    }
    best_t = 0.5 * (lo + hi);
    double best = f(best_t);
    const double e0 = f(0.0);
    if (e0 < best) {
      best = e0;
      best_t = 0.0;
    }
    if (f(1.0) < best) best_t = 1.0;
  }
  const double sd = f(best_t);  // leaves c, n at best_t
  const Eigen::Vector3d nw = tb.linear() * n;
  pa = a0 + best_t * (a1 - a0) - a.radius * nw;
  pb = tb * c;
  return sd - a.radius;
}

}  // namespace

double Primitive::bounding_radius() const noexcept {
  switch (kind) {
    case Kind::kSphere:
      return radius;
    case Kind::kCapsule:
      return radius + half_length;
    case Kind::kBox:
      return half.norm();
    case Kind::kCylinder:
      return std::hypot(radius, half_length);
  }
  return 0.0;
}

bool supported(const Primitive& a, const Primitive& b) noexcept { return a.swept() || b.swept(); }

void closest_segment_segment(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                             const Eigen::Vector3d& p2, const Eigen::Vector3d& q2, double& s,
                             double& t) noexcept {
  // Ericson, Real-Time Collision Detection, 5.1.9.
  const Eigen::Vector3d d1 = q1 - p1;
  const Eigen::Vector3d d2 = q2 - p2;
  const Eigen::Vector3d r = p1 - p2;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  if (a <= kTiny && e <= kTiny) {
    s = t = 0.0;
    return;
  }
  if (a <= kTiny) {
    s = 0.0;
    t = clamp01(f / e);
    return;
  }
  const double c = d1.dot(r);
  if (e <= kTiny) {
    t = 0.0;
    s = clamp01(-c / a);
    return;
  }
  const double b = d1.dot(d2);
  const double denom = a * e - b * b;
  s = denom > 0.0 ? clamp01((b * f - c * e) / denom) : 0.0;
  t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = clamp01(-c / a);
  } else if (t > 1.0) {
    t = 1.0;
    s = clamp01((b - c) / a);
  }
}

double point_sdf(const Primitive& b, const Eigen::Vector3d& p, Eigen::Vector3d& c,
                 Eigen::Vector3d& n) noexcept {
  switch (b.kind) {
    case Kind::kSphere:
    case Kind::kCapsule: {
      const double h = b.kind == Kind::kCapsule ? b.half_length : 0.0;
      const Eigen::Vector3d k(0.0, 0.0, std::clamp(p.z(), -h, h));
      const Eigen::Vector3d d = p - k;
      const double dist = d.norm();
      n = dist > 1e-12 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitZ();
      c = k + b.radius * n;
      return dist - b.radius;
    }
    case Kind::kBox: {
      const Eigen::Vector3d q = p.cwiseAbs() - b.half;
      if ((q.array() > 0.0).any()) {
        c = p.cwiseMax(-b.half).cwiseMin(b.half);
        const Eigen::Vector3d d = p - c;
        const double dist = d.norm();
        n = d / dist;
        return dist;
      }
      int k = 0;
      if (q.y() > q[k]) k = 1;
      if (q.z() > q[k]) k = 2;
      const double sg = p[k] >= 0.0 ? 1.0 : -1.0;
      n = Eigen::Vector3d::Zero();
      n[k] = sg;
      c = p;
      c[k] = sg * b.half[k];
      return q[k];
    }
    case Kind::kCylinder: {
      const double rho = std::hypot(p.x(), p.y());
      const double dr = rho - b.radius;
      const double dz = std::abs(p.z()) - b.half_length;
      const Eigen::Vector3d radial =
          rho > 1e-15 ? Eigen::Vector3d(p.x() / rho, p.y() / rho, 0.0) : Eigen::Vector3d::UnitX();
      const double sz = p.z() >= 0.0 ? 1.0 : -1.0;
      if (dr > 0.0 || dz > 0.0) {
        const double cr = std::min(rho, b.radius);
        c = Eigen::Vector3d(radial.x() * cr, radial.y() * cr,
                            std::clamp(p.z(), -b.half_length, b.half_length));
        const Eigen::Vector3d d = p - c;
        const double dist = d.norm();
        n = d / dist;
        return dist;
      }
      if (dr > dz) {
        n = radial;
        c = Eigen::Vector3d(radial.x() * b.radius, radial.y() * b.radius, p.z());
        return dr;
      }
      n = Eigen::Vector3d(0.0, 0.0, sz);
      c = Eigen::Vector3d(p.x(), p.y(), sz * b.half_length);
      return dz;
    }
  }
  c = p;
  n = Eigen::Vector3d::UnitZ();
  return 0.0;
}

double signed_distance(const Primitive& a, const Eigen::Isometry3d& ta, const Primitive& b,
                       const Eigen::Isometry3d& tb, Eigen::Vector3d& pa,
                       Eigen::Vector3d& pb) noexcept {
  if (a.swept() && b.swept()) return swept_swept(a, ta, b, tb, pa, pb);
  if (a.swept()) return swept_solid(a, ta, b, tb, pa, pb);
  if (b.swept()) return swept_solid(b, tb, a, ta, pb, pa);
  pa = ta.translation();
  pb = tb.translation();
  return -1.0;
}

}  // namespace sai::rt::geometry
