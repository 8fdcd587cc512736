// Arbitration between the operator and the recognised skill (dissertation Algorithm 2,
// eq. 5.1, 5.2, 5.10; DESIGN.md §5).
//
// Promises:
//  * Consumes timestamped operator samples (push_sample) and link events from netmon
//    (on_dropout / on_reconnect), and emits one goal per update period (tick). Modes:
//    Direct -> (dropout, skill recognised) ToSkill -> Skill -> (reconnect) Takeover -> Direct;
//    a dropout with no recognised skill, or a failed registration, holds the last goal.
//  * Policies: kSkillCpd (Algorithm 3 registration), kStandard (LQT reproduction from the robot's
//    current state, no registration), kNone (hold during a dropout, jump back on reconnection).
//  * Outside Direct the goal moves at most Delta_d (resample_step) per tick: the first skill goal
//  is
//    Delta_d from the last direct goal, the refined trajectory keeps Delta_d steps, and every
//    ToSkill / Skill / Takeover goal is rate-limited to Delta_d from the previous goal (kNone, the
//    paper's "no shared autonomy" baseline, is not: it holds and jumps back).
//  * Takeover (eq. 5.1, 5.10): blend b = (1 - alpha) xi_c + alpha h, alpha = 0, alpha_step, ..., 1
//    (the skill keeps advancing), the goal moving towards b by at most Delta_d per tick; once
//    alpha = 1 the goal pursues the operator's resampled path point (mode still kTakeover, alpha
//    reported as 1) and Direct resumes at the first tick where that point is within Delta_d. With
//    no divergence this is exactly the paper's 10-tick ramp; a skill that drifted from the operator
//    makes the hand-back longer instead of jumping. A hold (nothing recognised) hands back the same
//    way, from the held goal (alpha = 1 at once; refined() is then that single held point).
//  * kSkillCpd: the registration T of Algorithm 3 (register_skill) is applied to an LQT
//    continuation of the skill from the robot's current state (T^-1 of position and velocity) at
//    the HSMM progress: xi_c = T(LQT(...)), re-sampled at Delta_d from the robot. When the operator
//    draws the registered skill itself (SkillRegistration::on_skill, from the operator's raw
//    samples before the first dropout), and as the fallback, it is register_skill's closest-step
//    (eq. 5.9) continuation of T(skill).
//  * After a dropout the operator's resampled path resumes from the robot's goal when the first
//    new sample is within Delta_d + max(Delta_d, two pre-dropout sample steps) of it (the skill
//    kept up), keeping the operator's phase.
//  * Never emits a non-finite goal: NaN/Inf samples are rejected with an error and counted; a
//    non-finite computed goal is replaced by the last goal (hold). Before any sample, tick()
//    returns a goal with valid = false.
//  * Operator samples are expected at the skill models' sample period (the recognizer's rate).
//  * Direct goals follow the operator's Delta_d-resampled path one point per tick, at most
//    kMaxDirectLag points behind (then it skips ahead), so a fast stroke is not one big jump
//    (this skip is the only goal step above Delta_d, and only in Direct).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/skill/hsmm.hpp"
#include "host/skill/recognizer.hpp"
#include "host/skill/skill_cpd.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

enum class ArbitrationMode { kDirect, kToSkill, kSkill, kTakeover, kHold };
enum class SharedAutonomy { kNone, kStandard, kSkillCpd };

std::string_view to_string(ArbitrationMode mode);
std::string_view to_string(SharedAutonomy policy);

struct Goal {
  std::int64_t t_ns = 0;
  Eigen::VectorXd position;
  ArbitrationMode mode = ArbitrationMode::kDirect;
  double alpha = 1.0;  // weight of the operator (eq. 5.1); 1 while a hand-back catches up
  bool valid = false;
};

// Telemetry (issue 5 §1): mode, recognised skill, posterior, registration error, switch step.
struct SkillStatus {
  ArbitrationMode mode = ArbitrationMode::kDirect;
  int recognised = -1;
  std::string skill_name;
  double posterior = 0.0;
  double registration_error = 0.0;
  bool non_rigid = false;
  double switch_displacement = 0.0;
  std::int64_t rejected_samples = 0;
  std::string last_error;
};

class Arbitrator {
 public:
  static constexpr size_t kMaxDirectLag = 3;
  static Result<Arbitrator> create(std::vector<HsmmModel> models, const SkillCpdParams& params,
                                   SharedAutonomy policy = SharedAutonomy::kSkillCpd);

  void reset();
  Result<void> push_sample(std::int64_t t_ns, const Eigen::VectorXd& position);
  void on_dropout(std::int64_t t_ns);
  void on_reconnect(std::int64_t t_ns);
  Goal tick(std::int64_t t_ns);

  ArbitrationMode mode() const { return mode_; }
  const SkillStatus& status() const { return status_; }
  const SkillRecognizer& recognizer() const { return recognizer_; }
  const std::vector<HsmmModel>& models() const { return models_; }
  // The operator trajectory so far, resampled at Delta_d (xi_h*).
  Trajectory operator_path() const;
  const Trajectory& refined() const { return refined_; }

 private:
  Arbitrator(std::vector<HsmmModel> models, SkillRecognizer rec, const SkillCpdParams& params,
             SharedAutonomy policy);
  void switch_to_skill();
  Goal emit(std::int64_t t_ns, const Eigen::VectorXd& p, double alpha);
  Eigen::VectorXd limit_step(const Eigen::VectorXd& target) const;
  void start_takeover();
  Goal takeover_tick(std::int64_t t_ns);
  Eigen::VectorXd next_operator_point();

  std::vector<HsmmModel> models_;
  SkillRecognizer recognizer_;
  SkillCpdParams params_;
  SharedAutonomy policy_;
  DistanceResampler resampler_;
  std::vector<Eigen::VectorXd> path_;
  // The operator's raw samples since reset, while none has been lost to a dropout (register_skill's
  // time-aligned similarity); cleared and no longer kept after the first dropout.
  std::vector<Eigen::VectorXd> timed_;
  bool timed_ok_ = true;
  size_t timed_limit_ = 0;  // longest skill reproduction, in samples
  Eigen::VectorXd last_raw_, prev_raw_;
  bool has_raw_ = false;
  bool connected_ = true;
  bool gap_ = false;  // a dropout happened: restart the resampler at the next sample
  ArbitrationMode mode_ = ArbitrationMode::kDirect;
  Trajectory refined_;
  bool from_hold_ = false;  // the current takeover hands back from a hold (refined_ = held goal)
  int step_ = 0;
  size_t cursor_ = 0;  // next resampled operator point to send in Direct / Takeover
  double alpha_ = 1.0;
  std::optional<Eigen::VectorXd> last_goal_;
  SkillStatus status_;
};

}  // namespace sai::host::skill
