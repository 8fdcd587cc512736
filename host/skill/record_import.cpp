#include "host/skill/record_import.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "sai/v1/sai.pb.h"
#include "shared/io/atomic_file.hpp"
#include "shared/mcap/mcap_reader.hpp"

namespace sai::host::skill {
namespace {

namespace v1 = sai::v1;

// A Pose's position (an unset component is 0).
bool position_of(const v1::Pose& pose, Eigen::Vector3d& p) {
  if (!pose.has_position()) return false;
  p = Eigen::Vector3d(pose.position().x(), pose.position().y(), pose.position().z());
  return p.allFinite();
}

}  // namespace

Result<std::vector<RecordSample>> read_record(const std::filesystem::path& file,
                                              const std::string& arm, ReadInfo* info) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "cannot open recording '" + file.string() +
                          "' (an MCAP file written by sai-host: `saictl record start FILE.mcap`)");
  }
  std::vector<RecordSample> out;
  std::optional<Error> failed;
  std::uint64_t states = 0;
  const std::string topic = "/sai/robot_state";
  const std::string type = v1::RobotState::descriptor()->full_name();
  v1::RobotState rs;
  auto scan = mcap::scan(file, [&](const mcap::MessageView& m) {
    if (failed || m.channel->topic != topic) return;
    ++states;
    char at[96];
    std::snprintf(at, sizeof(at), ": %s message %llu (log time %llu ns): ", topic.c_str(),
                  static_cast<unsigned long long>(states),
                  static_cast<unsigned long long>(m.log_time_ns));
    const std::string where = file.string() + at;
    if (m.schema == nullptr || m.schema->name != type ||
        m.channel->message_encoding != "protobuf") {
      failed = Error{ErrorCode::kParse,
                     where + "the channel is '" + m.channel->message_encoding + "' " +
                         (m.schema != nullptr ? m.schema->name : std::string("(no schema)")) +
                         ", want protobuf " + type};
      return;
    }
    // Unknown fields (a newer sai-rt; the protocol only adds fields) are kept aside by protobuf.
    if (!rs.ParseFromArray(m.data.data(), static_cast<int>(m.data.size()))) {
      failed = Error{ErrorCode::kParse, where + "does not parse as " + type};
      return;
    }
    const v1::ArmState* a = nullptr;
    std::string known;
    for (const auto& cand : rs.arms()) {
      known += (known.empty() ? "" : ", ") + cand.arm();
      if (cand.arm() == arm) a = &cand;
    }
    if (a == nullptr) {
      failed = Error{ErrorCode::kNotFound,
                     where + "no arm '" + arm + "' (arms: " + known + "); use --arm"};
      return;
    }
    RecordSample s;
    if (a->servo_stamp_ns() == 0) {
      failed = Error{ErrorCode::kParse, where + "arm '" + arm + "' has no servo_stamp_ns"};
      return;
    }
    s.t = static_cast<double>(a->servo_stamp_ns()) * 1e-9;
    if (!a->has_ee_pose() || !position_of(a->ee_pose(), s.ee)) {
      failed = Error{ErrorCode::kParse,
                     where + "arm '" + arm + "' has no finite ee_pose.position (x, y, z)"};
      return;
    }
    s.goal_active = a->goal_active();
    s.goal.setZero();
    if (s.goal_active && (!a->has_goal() || !position_of(a->goal(), s.goal))) {
      failed = Error{ErrorCode::kParse,
                     where + "arm '" + arm + "' has goal_active but no finite goal.position"};
      return;
    }
    s.state = v1::SafetyState_Name(a->state());
    s.reason = a->reason();
    out.push_back(s);
  });
  if (!scan) {
    return make_error(scan.error().code,
                      scan.error().message +
                          " (sai-skills import-record reads MCAP recordings of sai-host; "
                          "`saictl record start FILE.mcap` makes one)");
  }
  if (failed) return std::unexpected(*failed);
  if (info != nullptr) {
    info->complete = scan->complete;
    info->stop_reason = scan->stop_reason;
    info->states = states;
  }
  if (states == 0) {
    std::string topics;
    for (const auto& [id, c] : scan->channels) topics += (topics.empty() ? "" : ", ") + c.topic;
    return make_error(ErrorCode::kParse,
                      file.string() + ": no " + topic + " messages (channels: " +
                          (topics.empty() ? std::string("none") : topics) +
                          "); was sai-rt connected to sai-host while recording?" +
                          (scan->complete ? "" : " The file is damaged: " + scan->stop_reason));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const RecordSample& x, const RecordSample& y) { return x.t < y.t; });
  // The same servo snapshot can be published twice: keep one sample per stamp.
  out.erase(std::unique(out.begin(), out.end(),
                        [](const RecordSample& x, const RecordSample& y) { return x.t == y.t; }),
            out.end());
  return out;
}

Result<Trajectory> import_record(const std::filesystem::path& file, const ImportOptions& o,
                                 ReadInfo* info) {
  if (!(o.dt_s > 0)) {
    return make_error(ErrorCode::kInvalidArgument, "--dt must be > 0");
  }
  auto rec = read_record(file, o.arm, info);
  if (!rec) return std::unexpected(rec.error());
  const auto& s = *rec;
  if (s.size() < 2) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": fewer than 2 samples of arm '" + o.arm + "'");
  }
  size_t first = 0, last = s.size() - 1;
  if (o.trim) {
    size_t i0 = 0;
    while (i0 < s.size() && !s[i0].goal_active) ++i0;
    if (i0 == s.size()) {
      return make_error(ErrorCode::kNotFound,
                        file.string() + ": arm '" + o.arm +
                            "' never had an active goal; record while `saictl stream` runs "
                            "(or import with --no-trim)");
    }
    const Eigen::Vector3d g0 = s[i0].goal;
    size_t i1 = i0;
    while (i1 < s.size() && (!s[i1].goal_active || (s[i1].goal - g0).norm() <= o.goal_eps_m)) ++i1;
    if (i1 == s.size()) {
      return make_error(ErrorCode::kNotFound,
                        file.string() +
                            ": the goal never left its first position (the streamed "
                            "reach is missing: recording stopped too early?)");
    }
    size_t i2 = i1;
    for (size_t i = i1 + 1; i < s.size(); ++i) {
      if (s[i].goal_active && (s[i].goal - s[i - 1].goal).norm() > 1e-7) i2 = i;
    }
    const double t_last = s[i2].t;
    size_t i3 = i2;
    for (size_t i = i2 + 1; i < s.size(); ++i) {
      // saictl releases the lease when its settle time is over, which holds the arm: the
      // recording of this reach ends there.
      if (s[i].state != "SAFETY_ENABLED") break;
      i3 = i;
      if (s[i].t - t_last >= o.max_tail_s) break;
      // Speed over >= 20 ms.
      size_t j = i;
      while (j > i2 && s[i].t - s[j].t < 0.02) --j;
      const double dt = s[i].t - s[j].t;
      // Settled means arrived: a pause short of the goal (a VM stall, the planner creeping)
      // does not end the reach.
      if (dt >= 0.02 && (s[i].ee - s[j].ee).norm() / dt < o.settle_speed_m_s &&
          s[i].t - t_last > 0.1 && (s[i].ee - s[i2].goal).norm() <= o.settle_distance_m) {
        break;
      }
    }
    first = i1 > 0 ? i1 - 1 : 0;
    last = i3;
    if (o.require_enabled) {
      for (size_t i = first; i <= last; ++i) {
        if (s[i].state != "SAFETY_ENABLED") {
          char buf[160];
          std::snprintf(buf, sizeof(buf), "%.3f s into the reach", s[i].t - s[first].t);
          return make_error(
              ErrorCode::kFault,
              file.string() + ": arm '" + o.arm + "' was " +
                  (s[i].state.empty() ? std::string("in an unknown state") : s[i].state) +
                  " (reason '" + s[i].reason + "') " + buf +
                  "; the reach is incomplete: record it again");
        }
      }
    }
  }
  const double t0 = s[first].t, t1 = s[last].t;
  if (!(t1 - t0 >= 2 * o.dt_s)) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": the reach spans only " + std::to_string(t1 - t0) + " s");
  }
  const int n = static_cast<int>(std::floor((t1 - t0) / o.dt_s + 1e-9)) + 1;
  Trajectory out(n, 3);
  size_t k = first;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * o.dt_s;
    while (k + 1 < last && s[k + 1].t < t) ++k;
    const auto& a = s[k];
    const auto& b = s[std::min(k + 1, last)];
    const double u = b.t > a.t ? std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
    out.row(i) = (100.0 * ((1 - u) * a.ee + u * b.ee)).transpose();
  }
  return out;
}

Result<void> write_demos_csv(const std::vector<Trajectory>& demos,
                             const std::filesystem::path& file) {
  if (demos.empty()) return make_error(ErrorCode::kInvalidArgument, "no demonstrations to write");
  const int dim = static_cast<int>(demos.front().cols());
  if (dim != 2 && dim != 3) {
    return make_error(ErrorCode::kInvalidArgument, "demonstrations must have 2 or 3 columns");
  }
  std::string os = dim == 3 ? "demo,t,x,y,z\n" : "demo,t,x,y\n";
  char buf[160];
  for (size_t d = 0; d < demos.size(); ++d) {
    if (demos[d].cols() != dim) {
      return make_error(ErrorCode::kInvalidArgument,
                        "demonstration " + std::to_string(d) + " has a different dimension");
    }
    for (Eigen::Index i = 0; i < demos[d].rows(); ++i) {
      if (dim == 3) {
        std::snprintf(buf, sizeof(buf), "%zu,%ld,%.4f,%.4f,%.4f\n", d, static_cast<long>(i),
                      demos[d](i, 0), demos[d](i, 1), demos[d](i, 2));
      } else {
        std::snprintf(buf, sizeof(buf), "%zu,%ld,%.4f,%.4f\n", d, static_cast<long>(i),
                      demos[d](i, 0), demos[d](i, 1));
      }
      os += buf;
    }
  }
  return io::write_file_atomic(file, os);
}

}  // namespace sai::host::skill
