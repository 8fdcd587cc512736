// Skill-CPD registration (dissertation §5.3.4, Algorithm 3, eq. 5.9).
//
// Promises:
//  * DistanceResampler / resample_by_distance(): emits a new point each time the path has moved
//    Delta_d away from the last emitted point, placed exactly Delta_d from it towards the path
//    (so consecutive points are exactly Delta_d apart; the paper's rule keeps raw samples and gives
//    steps between Delta_d and Delta_d + v dt).
//  * register_skill(): Algorithm 3. Rigid (similarity) CPD of the skill prefix up to the estimated
//    disconnection index onto the operator's resampled trajectory so far; if the mean distance of
//    the operator points to the registered skill exceeds P_rigid_error, a non-rigid CPD refines the
//    rigidly registered prefix and its smooth displacement field is applied to the whole skill.
//    Then the closest step to the robot position in a +-w window (eq. 5.9) and the refined
//    trajectory is re-sampled from the robot position onwards, so its first goal is Delta_d away
//    and every further step is Delta_d (the last one may be shorter).
//    With the operator's timed samples, the time-aligned similarity competes with the CPD one.
//  * SkillRegistration::apply() evaluates the registration used (similarity, then the non-rigid
//    displacement field when it was kept) at any points, e.g. a new LQT continuation of the skill.
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "host/skill/cpd.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/recognizer.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

struct SkillCpdParams {
  double resample_step = 0.6;  // Delta_d [data units, cm]
  int window = 10;             // w: closest-step window, +-steps
  double rigid_error = 0.1;    // P_rigid_error [cm]
  // Mean residual [cm] of the time-aligned similarity (register_skill's `timed`) at or below which
  // the operator is taken to be drawing the registered skill itself, at its pace (a replayed
  // skill; no human comes near 0.1 mm): the robot continues on it from the closest step (eq. 5.9)
  // instead of an LQT re-synthesis from its own state (which re-times the skill from the HSMM
  // progress and cuts its corners).
  double on_skill_error = 0.01;
  double alpha_step = 0.1;         // eq. 5.10
  RecognitionOptions recognition;  // lambda_minconf, the nearest-demonstration term
  double deadline_s = 0.05;        // lambda_deadline
  double update_period_s = 0.033;  // Delta_t
  double lqt_control_weight = 1e-5;
  CpdOptions rigid_cpd;  // transform-specific options (beta / lambda used by non-rigid)
  CpdOptions nonrigid_cpd;
};

// Online Delta_d resampling of a stream of positions.
class DistanceResampler {
 public:
  explicit DistanceResampler(double step) : step_(step) {}
  // Feeds one position; appends the emitted points (0, 1 or more) to `out`.
  void push(const Eigen::VectorXd& p, std::vector<Eigen::VectorXd>& out);
  void reset() { has_last_ = false; }
  void start_at(const Eigen::VectorXd& p) {
    last_ = p;
    has_last_ = true;
  }
  bool started() const { return has_last_; }
  const Eigen::VectorXd& last() const { return last_; }

 private:
  double step_;
  bool has_last_ = false;
  Eigen::VectorXd last_;
};

// Resampled path; the first point is path.row(0) (or `start` when given). If include_end, the last
// input point is appended when it is not already the last output point.
Trajectory resample_by_distance(const Trajectory& path, double step, bool include_end = false);
Trajectory resample_from(const Eigen::VectorXd& start, const Trajectory& path, double step,
                         bool include_end = true);
// Distance from p to the polyline (segments between consecutive rows).
double distance_to_polyline(const Eigen::VectorXd& p, const Trajectory& polyline);
Trajectory to_trajectory(const std::vector<Eigen::VectorXd>& points, int dim);

struct SkillRegistration {
  Trajectory refined;  // xi_c from the robot position onwards, Delta_d steps; row 0 = first goal
  bool non_rigid = false;
  double rigid_error = 0.0;  // E after the rigid step
  double error = 0.0;        // E of the registration used
  // The operator's timed samples matched the time-aligned similarity of the skill to within
  // on_skill_error (mean residual): they draw the registered skill itself, at its pace, and the
  // registration is that similarity (no non-rigid step).
  bool on_skill = false;
  double timed_residual = std::numeric_limits<double>::infinity();  // inf without timed samples
  int closest_dense_index = 0;
  RigidCpdResult rigid;
  NonRigidCpdResult nonrigid;  // valid when non_rigid
  // The registration T (rigid, then the non-rigid displacement field when used) at any points.
  Trajectory apply(const Trajectory& points) const;
};

// operator_path: xi_h* resampled at Delta_d, last row = robot position. skill: dense LQT
// reproduction (rows at the model's dt). progress: estimated fraction of the skill done.
// timed (optional): the operator's raw samples since the start of the trajectory, one per model
// dt and none lost. Under the paper's premise that the operator keeps the skill's velocity pattern
// (§5.3.4.1), sample i corresponds to skill row i; the similarity fitted on those correspondences
// (Umeyama) replaces the CPD similarity when it explains the operator's path better, and is the
// registration outright when its mean residual on the samples is at most on_skill_error
// (SkillRegistration::on_skill). It pins the scale and rotation that a nearly straight prefix
// leaves loose.
Result<SkillRegistration> register_skill(const Trajectory& operator_path, const Trajectory& skill,
                                         double progress, const SkillCpdParams& params,
                                         const Trajectory* timed = nullptr);

}  // namespace sai::host::skill
