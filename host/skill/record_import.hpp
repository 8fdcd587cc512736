// The importer that turns sai-host's MCAP recordings (host/record, `saictl record start
// FILE.mcap` or `sai-host --record DIR`; read by shared/mcap's reader) into skill demonstrations
// (`sai-skills import-record`, docs/skills.md "3D feeding task"; a tool, not part of serving).
//
// The end-effector positions of one arm from RobotState frames, time-stamped by the servo,
// trimmed to the streamed reach (from the first frame whose goal leaves the start plateau that
// `saictl stream` holds for 2 s, to when the arm has settled at the last goal (slower than
// settle_speed_m_s and within settle_distance_m of it) after the last goal change, at most
// max_tail_s, or is held because saictl released the lease after its settle time) and resampled
// to dt; written as `demo,t,x,y,z` (t = sample index, cm) like letters2d (demo_io.hpp).
// The /sai/robot_state channel's messages (protobuf sai.v1.RobotState) are parsed by protobuf;
// fields this build does not know (a newer sai-rt) are ignored, as the protocol only ever adds
// fields. A file whose recorder was killed is read up to its last complete chunk (ReadInfo says
// so). The JSON lines of `saictl record FILE` are not read (no shipped data set has any).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/skill/hsmm.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

// One end-effector sample of a recording.
struct RecordSample {
  double t = 0.0;      // s (servo stamp)
  Eigen::Vector3d ee;  // m
  bool goal_active = false;
  Eigen::Vector3d goal;  // m (zero when none)
  std::string state;     // e.g. "SAFETY_ENABLED"
  std::string reason;    // safety reason code, e.g. "user-hold"
};

// What reading a recording found beyond the samples.
struct ReadInfo {
  bool complete = true;      // false: damaged or cut short (read up to the last complete chunk)
  std::string stop_reason;   // why reading stopped early
  std::uint64_t states = 0;  // /sai/robot_state messages read
};

// Every /sai/robot_state message of `file` for `arm`, sorted by servo stamp (other channels are
// skipped). A file that is not MCAP, a channel of another schema, a message that does not parse
// or lacks the arm's ee_pose is an error naming the file, the message and the field.
Result<std::vector<RecordSample>> read_record(const std::filesystem::path& file,
                                              const std::string& arm, ReadInfo* info = nullptr);

struct ImportOptions {
  std::string arm = "right";
  double dt_s = 0.01;
  bool trim = true;                 // trim to the streamed reach (see the file comment)
  double goal_eps_m = 0.0005;       // goal motion threshold
  double settle_speed_m_s = 0.01;   // the arm has settled below this speed...
  double settle_distance_m = 0.01;  // ...within this distance of the last goal (not a pause)...
  double max_tail_s = 1.5;          // ...or this long after the last goal change
  bool require_enabled = true;      // a reach during which the arm left Enabled is an error
};

// Positions in cm, resampled to options.dt_s. With `trim`, a reach during which the arm was not
// Enabled (a hold: stale commands, lease expiry, host link lost) is an error naming the reason,
// so the reach can be recorded again.
Result<Trajectory> import_record(const std::filesystem::path& file, const ImportOptions& options,
                                 ReadInfo* info = nullptr);

// `demo,t,x,y,z` (t = sample index, positions as given, e.g. cm); demos numbered from 0.
Result<void> write_demos_csv(const std::vector<Trajectory>& demos,
                             const std::filesystem::path& file);

}  // namespace sai::host::skill
