// PourService: the pour task behind sai-host's gateway (issue 16 §3; docs/protocol.md
// "Pouring"). Validates PourRequest / PourCancel (finite, ranges, known arm with a wrist F/T
// sensor, known liquid / container / controller / policy file, one task at a time, the arm ready),
// runs one PourTask, turns its outputs into frames for sai-rt (ObstacleSet, GoalPose, CancelGoal)
// and publishes PourStatus telemetry (10 Hz while a task runs, on every phase change, the final
// one repeated for 2 s). The gateway checks the session and the lease first and calls abort() on
// every lease change. Library sai_pour_service (sai_host_pour + sai_proto).
#pragma once

#include <cstdint>
#include <deque>
#include <expected>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "host/pour/pour_task.hpp"
#include "proto/codec.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host::pour {

struct PourServiceOptions {
  PourSettings settings;
  // Where liquids/, containers/ and policies/ are looked up: empty: the config search path.
  std::filesystem::path config_dir;
};

class PourService {
 public:
  PourService(const robot::RobotModel& model, PourServiceOptions options);
  // pour.yaml from the config search path (host/pour.yaml), else the defaults.
  static Result<std::unique_ptr<PourService>> create(const robot::RobotModel& model);

  // Ok detail, or the Error to reply.
  std::expected<std::string, v1::Error> on_request(const v1::PourRequest& r, std::int64_t now_ns);
  std::expected<std::string, v1::Error> on_cancel(const v1::PourCancel& c, std::int64_t now_ns);
  void on_state(const v1::RobotState& rs, std::int64_t now_ns);
  // Steps the task; frames for sai-rt and PourStatus telemetry are appended.
  void tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt, std::vector<v1::Frame>& telemetry);
  // The lease ended or changed hands (the gateway has cancelled every goal).
  void abort(const std::string& reason, std::int64_t now_ns);

  bool active() const { return task_ && task_->active(); }
  // The running task needs no operator now (its pour, tilt-back and settle phases).
  bool autonomous() const { return active() && task_->autonomous(); }
  std::optional<std::string> active_arm() const;
  std::optional<v1::PourStatus> last_status() const { return last_; }
  const PourSettings& settings() const { return options_.settings; }

 private:
  v1::PourStatus make_status(std::int64_t now_ns) const;
  Result<std::filesystem::path> find(const std::string& kind, const std::string& name) const;

  robot::RobotModel model_;
  PourServiceOptions options_;
  std::unique_ptr<PourTask> task_;
  std::uint64_t pour_id_ = 0;
  std::int64_t next_status_ns_ = 0, final_until_ns_ = 0;
  std::string last_phase_;
  std::optional<v1::PourStatus> last_;
  std::optional<v1::ArmState> arm_state_;  // latest of the task's arm (validation)
  std::int64_t arm_state_ns_ = 0;
  std::deque<double> errors_;  // |error| of past pours within 10 g (observation [10])
};

}  // namespace sai::host::pour
