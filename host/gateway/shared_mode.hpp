// SharedMode: the gateway's MODE_SHARED (issue 5 §3, docs/skills.md "Shared mode"). Wraps the
// Skill-CPD arbitrator (host/skill) and the per-operator deadline detector (host/netmon) between
// the lease holder's teleop stream and sai-rt:
//
//  * Teleop samples of the shared arm are mapped into the skill frame (SkillFrame), taken at the
//    skill models' sample period (by the operator's sample stamps) and fed to arbitration; they
//    are not forwarded to sai-rt themselves.
//  * Arbitration ticks, and each tick's goal is mapped back to the world and sent to sai-rt as a
//    teleop sample (the operator's latest orientation; the coordinates off the skill plane are
//    the operator's latest). Every tick moves the goal by at most one Delta_d step, so the tick
//    period sets the speed: in direct mode it is the models' sample period (the goal keeps up
//    with the operator instead of lagging at Delta_d / Delta_t), otherwise (skill, takeover,
//    hold) Delta_d / v, clamped to [sample period, Delta_t], with v the operator's mean speed
//    over the last 0.3 s before the dropout: the skill continues at the operator's pace, never
//    slower than the paper's one step per Delta_t (Table 5.2: 33 ms).
//  * When no sample arrived for lambda_deadline the dropout is handed to arbitration at once and
//    the first refined goal is sent in the same call; the time from the deadline detection to that
//    goal being queued is the switch latency (SkillStatus.switch_latency_us). The next sample is a
//    reconnection: arbitration hands back with the alpha ramp (eq. 5.10).
//  * While the skill drives the robot (mode to_skill / skill), autonomy_active() is true: the
//    gateway keeps the operator's lease for up to max_autonomy_s so the robot is not held.
//  * A SkillStatus frame goes to operators at status_hz and on every mode change.
//  * Never sends a non-finite goal (arbitration holds instead; a non-finite world goal is dropped
//    and counted in last_error).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/gateway/gateway_config.hpp"
#include "host/netmon/deadline_detector.hpp"
#include "host/skill/arbitration.hpp"
#include "proto/codec.hpp"
#include "shared/error.hpp"

namespace sai::host {

// World point = origin + scale * axes * s (axes: 3 x d, orthonormal columns).
struct SkillFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double scale = 0.01;
  Eigen::MatrixXd axes;
  std::string plane;

  Eigen::VectorXd to_skill(const Eigen::Vector3d& world) const;
  // Skill coordinates from s; the world coordinates off the skill axes from `reference`.
  Eigen::Vector3d to_world(const Eigen::VectorXd& s, const Eigen::Vector3d& reference) const;
};

// plane: the world axes of the skill coordinates, 2 for 2D skills ("yz": skill x -> world y,
// skill y -> world z) or 3 ("xyz"); their number must be the skill dimension `dim`.
Result<SkillFrame> make_skill_frame(const std::string& plane, const Eigen::Vector3d& origin,
                                    double scale, int dim);

struct SharedModeOptions {
  std::filesystem::path models_dir;    // *.hsmm.yaml from `sai-host skills train`
  std::filesystem::path skill_config;  // empty: config/skills/skill_cpd.yaml
  skill::SharedAutonomy policy = skill::SharedAutonomy::kSkillCpd;
  SharedModeConfig config;
};

class SharedMode {
 public:
  static Result<std::unique_ptr<SharedMode>> create(const SharedModeOptions& options);

  // Enters shared mode for `arm` in `frame` (resets arbitration and the link monitor).
  void begin(const std::string& arm, SkillFrame frame);
  void end();
  bool active() const { return active_; }
  const std::string& arm() const { return arm_; }
  int skill_dim() const { return arb_.models().front().position_dim; }
  const SharedModeConfig& config() const { return options_.config; }
  skill::SharedAutonomy policy() const { return options_.policy; }

  // A validated teleop sample of the shared arm (arrival time now_ns on this host's clock).
  void on_teleop(const v1::TeleopSample& sample, std::int64_t now_ns);
  // Deadline detection and arbitration ticks; goals for sai-rt are appended to `to_rt`,
  // SkillStatus frames for operators to `to_ops`.
  void tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt, std::vector<v1::Frame>& to_ops);

  bool autonomy_active() const;
  v1::SkillStatus status() const;
  const skill::Arbitrator& arbitrator() const { return arb_; }
  const netmon::DeadlineDetector& link() const { return link_; }

 private:
  SharedMode(SharedModeOptions options, skill::Arbitrator arb, double sample_period_s,
             double update_period_s, double resample_step, std::int64_t deadline_ns);
  void emit(std::int64_t now_ns, std::vector<v1::Frame>& to_rt);
  std::int64_t tick_period_ns() const;

  SharedModeOptions options_;
  skill::Arbitrator arb_;
  netmon::DeadlineDetector link_;
  std::int64_t sample_period_ns_;
  std::int64_t update_period_ns_;
  double resample_step_;
  // The operator's recent samples (skill units, stamp) for its speed; frozen during a dropout.
  static constexpr std::size_t kSpeedWindow = 30;
  std::vector<std::pair<Eigen::VectorXd, std::int64_t>> recent_;
  std::size_t recent_next_ = 0;
  double operator_speed_ = 0.0;  // skill units / s
  bool active_ = false;
  std::string arm_;
  SkillFrame frame_;
  Eigen::Vector3d last_world_ = Eigen::Vector3d::Zero();
  v1::Quat orientation_;
  bool have_sample_ = false;
  std::int64_t next_sample_stamp_ = 0;
  std::int64_t next_tick_ns_ = 0;
  std::int64_t next_status_ns_ = 0;
  skill::ArbitrationMode last_mode_ = skill::ArbitrationMode::kDirect;
  std::uint64_t goal_seq_ = 0;
  std::uint64_t dropouts_ = 0;
  std::uint64_t reconnections_ = 0;
  double switch_latency_us_ = 0.0;
  double alpha_ = 1.0;
  std::string last_error_;
  Eigen::VectorXd last_goal_;  // skill units, the last goal sent
  bool in_switch_ = false;     // from a dropout to the first direct goal after it
  double switch_step_max_ = 0.0;
};

}  // namespace sai::host
