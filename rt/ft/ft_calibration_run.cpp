#include "rt/ft/ft_calibration_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "shared/realtime/clock.hpp"

namespace sai::rt {

std::vector<hal::JointArray> calibration_poses(const robot::ArmModel& arm, int count) {
  const int dof = arm.chain.dof();
  // Offsets (rad) for the last three joints: tilts about different axes in both directions,
  // ordered so that consecutive poses are close (short moves).
  static constexpr double kOffsets[][3] = {
      {0, 0, 0},      {0.8, 0, 0},      {0.8, 0.8, 0},   {0, 0.8, 0},
      {-0.8, 0.8, 0}, {-0.8, 0, 0},     {-0.8, -0.8, 0}, {0, -0.8, 0},
      {0.8, -0.8, 0}, {0.8, -0.8, 1.2}, {0, -0.8, 1.2},  {0, 0, 1.2},
      {0, 0.8, 1.2},  {0, 0.8, -1.0},   {0, 0, -1.0},    {0.8, 0, -1.0},
  };
  constexpr int kAvailable = static_cast<int>(sizeof(kOffsets) / sizeof(kOffsets[0]));
  std::vector<hal::JointArray> poses;
  for (int k = 0; k < std::min(count, kAvailable); ++k) {
    hal::JointArray q{};
    for (int j = 0; j < dof; ++j)
      q[static_cast<std::size_t>(j)] = arm.home[static_cast<std::size_t>(j)];
    for (int w = 0; w < 3 && dof - 3 + w >= 0; ++w) {
      const auto j = static_cast<std::size_t>(dof - 3 + w);
      const auto& lim = arm.limits[j];
      double v = q[j] + kOffsets[k][w];
      if (!lim.continuous) v = std::clamp(v, lim.pos_min + 0.1, lim.pos_max - 0.1);
      q[j] = v;
    }
    poses.push_back(q);
  }
  return poses;
}

namespace {

bool wait_snapshot(ServoLoop& loop, ServoSnapshot& snap) {
  for (int i = 0; i < 200; ++i) {
    if (loop.latest_snapshot(snap)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

}  // namespace

Result<FtCalibration> run_ft_calibration(ServoLoop& loop, const FtCalibrationRunOptions& options,
                                         const std::atomic<bool>& stop,
                                         const std::function<void(const std::string&)>& log) {
  const auto& arm = loop.arm();
  const int dof = arm.chain.dof();
  if (!loop.has_ft()) {
    return make_error(ErrorCode::kNotFound,
                      "F/T calibration: arm '" + arm.name +
                          "' has no F/T sensor; add an ft_sensor section to the robot YAML");
  }
  if (options.poses < 12) {
    return make_error(ErrorCode::kInvalidArgument,
                      "F/T calibration needs >= 12 poses, got " + std::to_string(options.poses));
  }
  const auto poses = calibration_poses(arm, options.poses);
  std::vector<FtPoseSample> samples;
  kinematics::ChainState fk;
  std::uint64_t seq = 0;
  ServoSnapshot snap;

  auto send = [&](const hal::JointArray& v) {
    Setpoint sp;
    sp.velocity = v;
    sp.stamp_ns = realtime::monotonic_ns();
    sp.seq = ++seq;
    loop.submit_setpoint(sp);
  };

  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto& target = poses[k];
    // Move: proportional joint-space approach, speed-capped; the servo limiter shapes it.
    const std::int64_t t_start = realtime::monotonic_ns();
    while (true) {
      if (stop.load()) return make_error(ErrorCode::kFault, "F/T calibration interrupted");
      if (!wait_snapshot(loop, snap)) {
        return make_error(ErrorCode::kTimeout,
                          "F/T calibration: no servo state (is sai-servo running?)");
      }
      if (snap.state == SafetyState::kFault) {
        return make_error(ErrorCode::kFault, std::string("F/T calibration: servo fault (") +
                                                 to_string(snap.reason) + ")");
      }
      double err_max = 0.0;
      hal::JointArray v{};
      for (int j = 0; j < dof; ++j) {
        const auto i = static_cast<std::size_t>(j);
        const double e = target[i] - snap.position[i];
        err_max = std::max(err_max, std::abs(e));
        // Speed-capped approach that can always stop in time: min(vmax, sqrt(a |e|), k |e|).
        const double vmax = options.max_speed_fraction * arm.limits[i].vel_max;
        const double a = 0.5 * arm.limits[i].acc_max;
        v[i] = std::copysign(std::min({vmax, std::sqrt(a * std::abs(e)), 4.0 * std::abs(e)}), e);
      }
      if (err_max < options.reach_tolerance) break;
      if (static_cast<double>(realtime::monotonic_ns() - t_start) * 1e-9 > options.pose_timeout_s) {
        return make_error(ErrorCode::kTimeout, "F/T calibration: pose " + std::to_string(k) +
                                                   " not reached within " +
                                                   std::to_string(options.pose_timeout_s) + " s");
      }
      send(v);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // Settle, then average.
    const hal::JointArray zero{};
    const std::int64_t settle_end =
        realtime::monotonic_ns() + static_cast<std::int64_t>(options.settle_s * 1e9);
    while (realtime::monotonic_ns() < settle_end) {
      send(zero);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    hal::JointArray q_sum{};
    int n = 0;
    std::uint64_t last_sample = 0;
    const std::int64_t avg_end =
        realtime::monotonic_ns() + static_cast<std::int64_t>(options.average_s * 1e9);
    while (realtime::monotonic_ns() < avg_end) {
      send(zero);
      if (loop.latest_snapshot(snap) && snap.ft_sample_count != last_sample) {
        last_sample = snap.ft_sample_count;
        for (std::size_t i = 0; i < 3; ++i) {
          f[static_cast<Eigen::Index>(i)] += snap.wrench_raw[i];
          t[static_cast<Eigen::Index>(i)] += snap.wrench_raw[i + 3];
        }
        for (int j = 0; j < dof; ++j)
          q_sum[static_cast<std::size_t>(j)] += snap.position[static_cast<std::size_t>(j)];
        ++n;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (n == 0) {
      return make_error(ErrorCode::kTimeout,
                        "F/T calibration: no F/T samples at pose " + std::to_string(k) +
                            " (is the robot's ft_sensor configured and the sensor streaming?)");
    }
    hal::JointArray q{};
    for (int j = 0; j < dof; ++j)
      q[static_cast<std::size_t>(j)] = q_sum[static_cast<std::size_t>(j)] / n;
    arm.chain.forward(std::span<const double>(q.data(), static_cast<std::size_t>(dof)), fk);
    FtPoseSample s;
    s.r_world_sensor =
        (fk.link[static_cast<std::size_t>(loop.ft_mount().link)] * loop.ft_mount().pose_in_link)
            .linear();
    s.force = f / n;
    s.torque = t / n;
    samples.push_back(s);
    if (log) {
      std::ostringstream os;
      os.precision(4);
      os << "pose " << (k + 1) << "/" << poses.size() << ": " << n << " samples, F = ["
         << s.force.transpose() << "] N";
      log(os.str());
    }
  }
  return calibrate_ft(samples);
}

}  // namespace sai::rt
