// PlannerThread: one per arm (DESIGN.md §3: SCHED_FIFO 80, name "sai-plan-<arm>"). At the
// planning rate it takes the latest goal, obstacle set and servo snapshot, runs its Planner and
// hands a new plan to the servo loop (latest plan wins). Goals and obstacles arrive through
// triple buffers (one writer thread each, normally comms). Planning time goes into a 1 us-bin
// histogram; a step that overruns its period is counted as a missed deadline; failures are
// counted and reported to the servo loop (Hold with reason planner-failure once the last plan
// runs out). Motion authority: the goal is dropped as soon as the servo snapshot's goal floor
// passes its stamp; every plan carries the stamp and seq of the goal it serves.
// Planned horizon (issue 19 §2): after an accepted step, at most horizon_rate_hz, the planner's
// horizon (Planner::horizon) goes into a bounded SPSC queue the comms thread drains
// (pop_horizon); a full queue drops it and counts it -- the planner thread never waits and never
// allocates for it (tests/unit/test_planner.cpp, PlanHorizon*).
#pragma once

#include <atomic>
#include <thread>

#include "rt/plan/planner.hpp"
#include "rt/runtime/rt_setup.hpp"
#include "shared/realtime/latency_histogram.hpp"
#include "shared/realtime/spsc_queue.hpp"
#include "shared/realtime/triple_buffer.hpp"

namespace sai::rt {

struct PlannerThreadOptions {
  double rate_hz = 100.0;
  RtThreadOptions thread{"sai-plan", 80, -1};
  RtMode mode = RtMode::kBestEffort;
  std::int64_t histogram_max_us = 200000;
  double horizon_rate_hz = 10.0;  // planned-horizon telemetry per arm; 0: none
};

struct PlannerStats {
  std::uint64_t steps = 0;
  std::uint64_t plans = 0;
  std::uint64_t failures = 0;
  std::uint64_t missed_deadlines = 0;
  PlanStatus last_status = PlanStatus::kNoGoal;
  std::uint64_t goals_dropped = 0;  // goals cleared by the servo loop (motion authority)
  const char* last_failure = "";    // Planner::failure_reason() of the last failed step ("": none)
  std::uint64_t horizons = 0;       // planned horizons queued for the comms thread
  std::uint64_t horizons_dropped = 0;  // not queued: the queue was full
};

class PlannerThread {
 public:
  PlannerThread(ServoLoop& loop, Planner& planner, PlannerThreadOptions options);
  ~PlannerThread();
  PlannerThread(const PlannerThread&) = delete;
  PlannerThread& operator=(const PlannerThread&) = delete;

  Result<RtThreadReport> start();
  void request_stop() noexcept { stop_.store(true, std::memory_order_release); }
  void join();

  // One writer thread each.
  void submit_goal(const GoalPose& goal) noexcept { goals_.write(goal); }
  void submit_obstacles(const ObstacleSet& obstacles) noexcept { obstacles_.write(obstacles); }

  PlannerStats stats() const;
  // The one consumer (the comms thread): the oldest queued horizon; false when none.
  bool pop_horizon(PlannedHorizon& out) noexcept { return horizons_.try_pop(out); }
  const char* planner_name() const noexcept { return planner_.name(); }
  // Valid after join().
  const realtime::LatencyHistogram& plan_time() const { return plan_time_; }

  // One planning step at `now_ns` (what the thread does each period; public for tests).
  PlanStatus step(std::int64_t now_ns) noexcept;

 private:
  void run() noexcept;
  void publish_horizon(std::int64_t now_ns) noexcept;

  ServoLoop& loop_;
  Planner& planner_;
  PlannerThreadOptions options_;
  realtime::TripleBuffer<GoalPose> goals_;
  realtime::TripleBuffer<ObstacleSet> obstacles_;
  GoalPose goal_{};
  bool have_goal_ = false;
  ObstacleSet obstacle_set_{};
  ServoSnapshot state_{};
  bool have_state_ = false;
  Plan plan_{};
  std::uint64_t plan_seq_ = 0;
  realtime::LatencyHistogram plan_time_;
  static constexpr std::size_t kHorizonQueue = 4;
  realtime::SpscQueue<PlannedHorizon, kHorizonQueue> horizons_;
  PlannedHorizon horizon_{};
  std::int64_t last_horizon_ns_ = 0;
  std::atomic<std::uint64_t> horizons_sent_{0};
  std::atomic<std::uint64_t> horizons_dropped_{0};
  std::atomic<std::uint64_t> steps_{0};
  std::atomic<std::uint64_t> plans_{0};
  std::atomic<std::uint64_t> failures_{0};
  std::atomic<std::uint64_t> missed_{0};
  std::atomic<std::uint64_t> goals_dropped_{0};
  std::atomic<PlanStatus> last_status_{PlanStatus::kNoGoal};
  std::atomic<const char*> last_failure_{""};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace sai::rt
