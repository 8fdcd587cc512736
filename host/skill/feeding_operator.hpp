// The 3-D feeding-like task of dissertation §5.4.4 on the simulated Movo (issue 5 §3): a scripted
// operator with human-like variability (a tool of `sai-skills feeding-operator`, docs/skills.md
// "3D feeding task"; not part of serving).
//
// Every reach starts at the bowl, passes a lift via-point above the table and ends at one of
// three destinations. Each reach is the minimum-jerk trajectory through its via-point (per axis
// two quintics, C4 at the via-point: the Flash & Hogan via-point solution), zero velocity and
// acceleration at both ends; per reach a seeded random duration, via-point timing, via-point and
// end-point jitter, and small smooth noise (random sinusoids windowed by sin^2(pi s), so the ends
// stay exact and at rest). Output: generic CSV `t,x,y,z` (s, m, world frame) for
// `saictl stream FILE.csv`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::host::skill {

struct FeedingDestination {
  std::string name;
  Eigen::Vector3d position;  // world frame, m
};

struct FeedingScene {
  std::string arm = "right";
  Eigen::Vector3d start;  // the bowl, m
  std::vector<FeedingDestination> destinations;
  double lift_m = 0.12;        // via-point height above the higher of start and end
  double via_fraction = 0.45;  // where along start->end (horizontally) the via-point is
};

// The Movo right arm's table (world frame, x forward, z up): bowl and three destinations 15-26 cm
// away horizontally, all inside the right arm's reach with the home orientation.
FeedingScene default_feeding_scene();

struct OperatorOptions {
  int per_destination = 5;
  unsigned seed = 1;
  double rate_hz = 100.0;         // output sample rate
  double duration_s = 2.0;        // mean reach duration (Table 5.2: ~200 samples at 0.01 s)
  double duration_jitter = 0.15;  // relative, uniform +-
  double via_time_jitter = 0.08;  // via-point time fraction, uniform +- around its nominal
  double via_jitter_m = 0.02;     // via-point, Gaussian stddev per axis
  double end_jitter_m = 0.012;    // destination (and start), Gaussian stddev per axis
  double noise_m = 0.002;         // smooth noise amplitude (stddev per axis)
  std::vector<std::string> only;  // destinations to generate (empty = all)
};

struct Reach {
  std::string destination;
  int index = 0;  // 0-based within its destination
  double duration_s = 0.0;
  double via_time_s = 0.0;
  Eigen::Vector3d start, via, end;  // m
  std::vector<double> t;            // s
  Eigen::MatrixXd positions;        // rows = samples, 3 columns, m
};

// Minimum-jerk profile s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0, 1] (clamped).
double min_jerk(double u);

// The minimum-jerk trajectory from a through v (at time tv) to b (at time T), at rest at both
// ends, evaluated at `t` (one row per time). Exact via-point passage at tv.
Eigen::MatrixXd min_jerk_via(const Eigen::Vector3d& a, const Eigen::Vector3d& v,
                             const Eigen::Vector3d& b, double tv, double T,
                             const std::vector<double>& t);

Result<std::vector<Reach>> generate_feeding_reaches(const FeedingScene& scene,
                                                    const OperatorOptions& options);

// `t,x,y,z` (s, m) for `saictl stream`.
Result<void> write_reach_csv(const Reach& reach, const std::filesystem::path& file);

}  // namespace sai::host::skill
