// CommsThread: sai-rt's link to sai-host (DESIGN.md §1, §3; issue 4 §2). Normal priority, the
// only thread of sai-rt that touches ZeroMQ or protobuf. It binds a SUB socket for commands
// from the host (teleop samples and goals -> PlannerThread::submit_goal, obstacle sets ->
// submit_obstacles, joint jog -> ServoLoop::submit_setpoint, e-stop / reset / hold ->
// post_event) and a PUB socket for the robot state (default 250 Hz) and timing statistics
// (1 Hz). It is the one writer of setpoints, goals, obstacles and events, and the one reader of
// ServoLoop::latest_snapshot, so the RT threads only see fixed-size structs through their
// lock-free buffers.
// Link loss: once the host has been heard, silence longer than host_timeout_ms puts every arm
// into Hold (reason user-hold; RobotState.host_link_ok = false) -- resuming needs a reset.
// Motion authority (docs/safety.md): e-stop goes to ServoLoop::request_estop (a sticky atomic, no
// queue), hold and link loss to hold_all, CancelGoal to cancel_goals; a full event queue counts
// events_dropped (ArmState.events_dropped). An exception inside the thread holds every arm and
// sets failed().
// Jog samples applied by the servo loop are matched by sequence number: the first snapshot that
// shows a sample's seq gives its applied time, published in ArmState.applied_*.
// Who may command (issue 13 §2, docs/safety.md): the default endpoint is ipc:// in a private
// folder (proto::default_rt_endpoint, mode 0700); a non-loopback tcp:// endpoint is refused
// unless `keys_dir` is set, which makes both sockets CURVE servers (keys_dir/rt.key) admitting
// only the host's key (keys_dir/host.pub, checked by a ZAP handler and on every frame's User-Id).
// Frames are capped at ZMQ_MAXMSGSIZE, must carry Header.source == proto::kHostSource, and every
// field is validated again here (proto/command_checks.hpp: known arms, unit quaternions, the
// robot's workspace box, joint velocity limits, obstacle shapes/sizes/count, modes) before it
// reaches a planner or servo loop; a bad frame is counted in `rejected` and dropped.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/registry.hpp"
#include "proto/command_checks.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/servo/servo_loop.hpp"
#include "rt/servo/servo_thread.hpp"
#include "shared/error.hpp"
#include "shared/realtime/latency_histogram.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

struct CommsArm {
  const robot::ArmModel* model = nullptr;
  ServoLoop* loop = nullptr;
  PlannerThread* planner = nullptr;  // null: goals for this arm are rejected
};

struct CommsOptions {
  std::string endpoint;            // base (proto/endpoint.hpp); empty: proto::default_rt_endpoint()
  std::filesystem::path keys_dir;  // CURVE: rt.key + host.pub; empty: no CURVE (loopback only)
  // Goals and teleop samples outside this box (world frame, m) are refused; unset: any
  // position (tests only: sai-rt will not serve a host without the robot's workspace).
  std::optional<proto::Box3> workspace;
  std::string robot_name;
  double state_rate_hz = 250.0;
  double stats_rate_hz = 1.0;
  double host_timeout_ms = 100.0;
  // Per arm (index as in `arms`; missing or empty: none), the simulated liquid's real-time
  // factor (hal::ArmBackend::liquid_realtime_factor) for ArmState.liquid_realtime_factor.
  // Called from the comms thread only.
  std::vector<std::function<double()>> liquid_realtime_factor;
  // Per arm, the simulated liquid's ground truth (hal::ArmBackend::liquid_truth) for
  // ArmState.twin_poured_g / twin_spilled_g (unset on real HALs). Comms thread only.
  std::vector<std::function<hal::SimLiquidTruth()>> liquid_truth;
};

struct CommsStats {
  std::uint64_t frames = 0;
  std::uint64_t rejected = 0;
  std::uint64_t seq_gaps = 0;
  std::uint64_t states = 0;
  std::uint64_t goals = 0;
  std::uint64_t jogs = 0;
  std::uint64_t events = 0;
  std::uint64_t link_losses = 0;
  std::uint64_t foreign = 0;  // frames dropped for another Header.source or CURVE User-Id
};

class CommsThread {
 public:
  CommsThread(std::vector<CommsArm> arms, const ServoThread* servo, CommsOptions options);
  ~CommsThread();
  CommsThread(const CommsThread&) = delete;
  CommsThread& operator=(const CommsThread&) = delete;

  // Validates the options, binds both sockets (errors name the endpoint and the fix) and starts
  // the thread.
  Result<void> start();
  void request_stop() noexcept { stop_.store(true, std::memory_order_release); }
  void join();
  CommsStats stats() const;
  // End-to-end latency of the applied jog samples: operator sample stamp -> the servo snapshot
  // that first shows the sample applied (1 us bins up to 100 ms). Read only after join().
  const realtime::LatencyHistogram& command_latency() const;
  // True once the thread has died of an exception (the arms were held); sai-rt stops.
  bool failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  // Test hook: the next loop iteration throws (proves the catch-all holds the arms).
  void inject_failure() noexcept { inject_failure_.store(true, std::memory_order_release); }

 private:
  struct Impl;
  void run() noexcept;
  void serve();

  std::vector<CommsArm> arms_;
  const ServoThread* servo_;
  CommsOptions options_;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::atomic<bool> inject_failure_{false};
  std::atomic<std::uint64_t> frames_{0}, rejected_{0}, seq_gaps_{0}, states_{0}, goals_{0},
      jogs_{0}, events_{0}, link_losses_{0}, foreign_{0};
  std::thread thread_;
};

}  // namespace sai::rt
