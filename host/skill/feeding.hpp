// The 3-D feeding-like task of dissertation §5.4.4 on the simulated Movo (issue 5 §3): a scripted
// operator with human-like variability, and the importer that turns `saictl record` telemetry
// (JSON lines) into skill demonstrations (docs/skills.md, "3D feeding task").
//
// Operator: every reach starts at the bowl, passes a lift via-point above the table and ends at
// one of three destinations. Each reach is the minimum-jerk trajectory through its via-point
// (per axis two quintics, C4 at the via-point: the Flash & Hogan via-point solution), zero
// velocity and acceleration at both ends; per reach a seeded random duration, via-point timing,
// via-point and end-point jitter, and small smooth noise (random sinusoids windowed by
// sin^2(pi s), so the ends stay exact and at rest). Output: generic CSV `t,x,y,z` (s, m, world
// frame) for `saictl stream FILE.csv`.
//
// Importer: the end-effector positions of one arm from RobotState frames, time-stamped by the
// servo, trimmed to the streamed reach (from the first frame whose goal leaves the start plateau
// that `saictl stream` holds for 2 s, to when the arm has settled at the last goal (slower than
// settle_speed_m_s and within settle_distance_m of it) after the last goal change, at most
// max_tail_s, or is held because saictl released the lease after its settle time) and
// resampled to dt; written as `demo,t,x,y,z` (t = sample index, cm) like letters2d.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/skill/hsmm.hpp"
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

// One end-effector sample of a recording.
struct RecordSample {
  double t = 0.0;      // s (servo stamp)
  Eigen::Vector3d ee;  // m
  bool goal_active = false;
  Eigen::Vector3d goal;  // m (zero when none)
  std::string state;     // e.g. "SAFETY_ENABLED"
  std::string reason;    // safety reason code, e.g. "user-hold"
};

// All RobotState frames of `file` for `arm` (other frames, e.g. TimingStats, are skipped). A line
// that is not valid JSON, is truncated, or lacks the arm's eePose is an error naming the file
// and the line.
Result<std::vector<RecordSample>> read_record_jsonl(const std::filesystem::path& file,
                                                    const std::string& arm);

struct ImportOptions {
  std::string arm = "right";
  double dt_s = 0.01;
  bool trim = true;                // trim to the streamed reach (see the file comment)
  double goal_eps_m = 0.0005;      // goal motion threshold
  double settle_speed_m_s = 0.01;  // the arm has settled below this speed...
  double settle_distance_m = 0.01; // ...within this distance of the last goal (not a pause)...
  double max_tail_s = 1.5;         // ...or this long after the last goal change
  bool require_enabled = true;     // a reach during which the arm left Enabled is an error
};

// Positions in cm, resampled to options.dt_s. With `trim`, a reach during which the arm was not
// Enabled (a hold: stale commands, lease expiry, host link lost) is an error naming the reason,
// so the reach can be recorded again.
Result<Trajectory> import_record(const std::filesystem::path& file, const ImportOptions& options);

// `demo,t,x,y,z` (t = sample index, positions as given, e.g. cm); demos numbered from 0.
Result<void> write_demos_csv(const std::vector<Trajectory>& demos,
                             const std::filesystem::path& file);

}  // namespace sai::host::skill
