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
//  * Takeover blends goal = (1 - alpha) xi_c + alpha h with alpha += alpha_step per tick (eq. 5.10).
//  * Never emits a non-finite goal: NaN/Inf samples are rejected with an error and counted; a
//    non-finite computed goal is replaced by the last goal (hold). Before any sample, tick() returns
//    a goal with valid = false.
//  * Operator samples are expected at the skill models' sample period (the recognizer's rate).
//  * Direct goals follow the operator's Delta_d-resampled path one point per tick, at most
//    kMaxDirectLag points behind (then it skips ahead), so a fast stroke is not one big jump.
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
  double alpha = 1.0;  // weight of the operator (eq. 5.1)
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
  Eigen::VectorXd next_operator_point();

  std::vector<HsmmModel> models_;
  SkillRecognizer recognizer_;
  SkillCpdParams params_;
  SharedAutonomy policy_;
  DistanceResampler resampler_;
  std::vector<Eigen::VectorXd> path_;
  Eigen::VectorXd last_raw_, prev_raw_;
  bool has_raw_ = false;
  bool connected_ = true;
  bool gap_ = false;  // a dropout happened: restart the resampler at the next sample
  ArbitrationMode mode_ = ArbitrationMode::kDirect;
  Trajectory refined_;
  int step_ = 0;
  size_t cursor_ = 0;  // next resampled operator point to send in Direct / Takeover
  double alpha_ = 1.0;
  std::optional<Eigen::VectorXd> last_goal_;
  SkillStatus status_;
};

}  // namespace sai::host::skill
