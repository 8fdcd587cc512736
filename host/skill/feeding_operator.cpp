#include "host/skill/feeding_operator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <utility>

#include <Eigen/Dense>

#include "shared/io/atomic_file.hpp"

namespace sai::host::skill {

FeedingScene default_feeding_scene() {
  // Right arm (base at (0, -0.135, 1.0), home end effector at about (0.85, -0.49, 0.52)). The
  // bowl sits to the right of the table centre; the three cups are to the left-back, left and
  // forward of it, so the reaches differ in direction from their first centimetres.
  FeedingScene s;
  s.arm = "right";
  s.start = {0.75, -0.40, 0.58};
  s.destinations = {{"cup_a", {0.60, -0.20, 0.62}},
                    {"cup_b", {0.80, -0.14, 0.62}},
                    {"cup_c", {0.86, -0.30, 0.62}}};
  s.lift_m = 0.12;
  s.via_fraction = 0.45;
  return s;
}

double min_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

namespace {

// Per axis: segment 1 on [0, tv], segment 2 on [0, T - tv] (local time); returns the 6 + 6
// polynomial coefficients (ascending powers).
std::pair<Eigen::Matrix<double, 6, 1>, Eigen::Matrix<double, 6, 1>> via_coefficients(
    double a, double v, double b, double tv, double T) {
  const double t1 = tv, t2 = T - tv;
  // Unknowns: c3 c4 c5 d1 d2 d3 d4 d5 (c0 = a, c1 = c2 = 0, d0 = v).
  Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> r = Eigen::Matrix<double, 8, 1>::Zero();
  auto pw = [](double x, int k) { return std::pow(x, k); };
  // p1(t1) = v
  A(0, 0) = pw(t1, 3);
  A(0, 1) = pw(t1, 4);
  A(0, 2) = pw(t1, 5);
  r(0) = v - a;
  // p2(t2) = b, p2'(t2) = 0, p2''(t2) = 0
  for (int k = 1; k <= 5; ++k) {
    A(1, 2 + k) = pw(t2, k);
    A(2, 2 + k) = k * pw(t2, k - 1);
    if (k >= 2) A(3, 2 + k) = k * (k - 1) * pw(t2, k - 2);
  }
  r(1) = b - v;
  // Continuity of the 1st..4th derivatives at the via-point: p1^(n)(t1) = n! d_n.
  const double fact[5] = {1, 1, 2, 6, 24};
  for (int n = 1; n <= 4; ++n) {
    const int row = 3 + n;
    for (int k = 3; k <= 5; ++k) {
      if (k < n) continue;
      double c = 1.0;
      for (int j = 0; j < n; ++j) c *= (k - j);
      A(row, k - 3) = c * pw(t1, k - n);
    }
    A(row, 2 + n) = -fact[n];
  }
  const Eigen::Matrix<double, 8, 1> x = A.fullPivLu().solve(r);
  Eigen::Matrix<double, 6, 1> c, d;
  c << a, 0, 0, x(0), x(1), x(2);
  d << v, x(3), x(4), x(5), x(6), x(7);
  return {c, d};
}

double poly(const Eigen::Matrix<double, 6, 1>& c, double t) {
  double y = 0.0;
  for (int k = 5; k >= 0; --k) y = y * t + c(k);
  return y;
}

}  // namespace

Eigen::MatrixXd min_jerk_via(const Eigen::Vector3d& a, const Eigen::Vector3d& v,
                             const Eigen::Vector3d& b, double tv, double T,
                             const std::vector<double>& t) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(t.size()), 3);
  for (int ax = 0; ax < 3; ++ax) {
    const auto [c, d] = via_coefficients(a(ax), v(ax), b(ax), tv, T);
    for (size_t i = 0; i < t.size(); ++i) {
      const double ti = std::clamp(t[i], 0.0, T);
      out(static_cast<Eigen::Index>(i), ax) = ti <= tv ? poly(c, ti) : poly(d, ti - tv);
    }
  }
  return out;
}

Result<std::vector<Reach>> generate_feeding_reaches(const FeedingScene& scene,
                                                    const OperatorOptions& o) {
  if (o.per_destination < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "per-destination must be >= 1, got " + std::to_string(o.per_destination));
  }
  if (!(o.rate_hz > 0) || !(o.duration_s > 0.2) ||
      !(o.duration_jitter >= 0 && o.duration_jitter < 0.5) ||
      !(o.via_time_jitter >= 0 && o.via_time_jitter < 0.3) || !(o.via_jitter_m >= 0) ||
      !(o.end_jitter_m >= 0) || !(o.noise_m >= 0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "operator options out of range: rate > 0, duration > 0.2 s, duration jitter "
                      "in [0, 0.5), via time jitter in [0, 0.3), jitters and noise >= 0");
  }
  for (const auto& name : o.only) {
    bool found = false;
    for (const auto& d : scene.destinations) found = found || d.name == name;
    if (!found) {
      std::string known;
      for (const auto& d : scene.destinations) known += (known.empty() ? "" : ", ") + d.name;
      return make_error(ErrorCode::kInvalidArgument,
                        "unknown destination '" + name + "'; known: " + known);
    }
  }
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unif(-1.0, 1.0);
  auto jitter = [&](double s) {
    return Eigen::Vector3d(s * gauss(rng), s * gauss(rng), s * gauss(rng));
  };
  std::vector<Reach> out;
  for (const auto& dest : scene.destinations) {
    // Every destination draws the same number of random numbers, so the reaches of one
    // destination do not depend on which others are generated.
    const bool wanted =
        o.only.empty() || std::find(o.only.begin(), o.only.end(), dest.name) != o.only.end();
    for (int i = 0; i < o.per_destination; ++i) {
      Reach r;
      r.destination = dest.name;
      r.index = i;
      r.duration_s = o.duration_s * (1.0 + o.duration_jitter * unif(rng));
      const double via_frac = std::clamp(0.45 + o.via_time_jitter * unif(rng), 0.2, 0.8);
      r.via_time_s = via_frac * r.duration_s;
      r.start = scene.start + 0.5 * jitter(o.end_jitter_m);
      r.end = dest.position + jitter(o.end_jitter_m);
      Eigen::Vector3d via = scene.start + scene.via_fraction * (dest.position - scene.start);
      via.z() = std::max(scene.start.z(), dest.position.z()) + scene.lift_m;
      r.via = via + jitter(o.via_jitter_m);
      // Smooth noise: 3 sinusoids per axis, 0.5-2 Hz, windowed by sin^2(pi t / T).
      double amp[3][3], freq[3][3], phase[3][3];
      for (int ax = 0; ax < 3; ++ax) {
        for (int k = 0; k < 3; ++k) {
          amp[ax][k] = o.noise_m * gauss(rng) / std::sqrt(3.0) * std::sqrt(2.0);
          freq[ax][k] = 1.25 + 0.75 * unif(rng);
          phase[ax][k] = std::numbers::pi * unif(rng);
        }
      }
      if (!wanted) continue;
      const int n = static_cast<int>(std::ceil(r.duration_s * o.rate_hz)) + 1;
      r.t.resize(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k)
        r.t[static_cast<size_t>(k)] = std::min(k / o.rate_hz, r.duration_s);
      r.positions = min_jerk_via(r.start, r.via, r.end, r.via_time_s, r.duration_s, r.t);
      for (int k = 0; k < n; ++k) {
        const double tk = r.t[static_cast<size_t>(k)];
        const double w = std::pow(std::sin(std::numbers::pi * tk / r.duration_s), 2);
        for (int ax = 0; ax < 3; ++ax) {
          double e = 0.0;
          for (int j = 0; j < 3; ++j) {
            e += amp[ax][j] * std::sin(2 * std::numbers::pi * freq[ax][j] * tk + phase[ax][j]);
          }
          r.positions(k, ax) += w * e;
        }
      }
      out.push_back(std::move(r));
    }
  }
  return out;
}

Result<void> write_reach_csv(const Reach& reach, const std::filesystem::path& file) {
  std::string os = "t,x,y,z\n";
  char buf[128];
  for (Eigen::Index i = 0; i < reach.positions.rows(); ++i) {
    std::snprintf(buf, sizeof(buf), "%.4f,%.6f,%.6f,%.6f\n", reach.t[static_cast<size_t>(i)],
                  reach.positions(i, 0), reach.positions(i, 1), reach.positions(i, 2));
    os += buf;
  }
  return io::write_file_atomic(file, os);
}

}  // namespace sai::host::skill
