#include "rt/plan/planner_thread.hpp"

#include <future>

#include "shared/realtime/clock.hpp"

namespace sai::rt {

PlannerThread::PlannerThread(ServoLoop& loop, Planner& planner, PlannerThreadOptions options)
    : loop_(loop),
      planner_(planner),
      options_(std::move(options)),
      plan_time_(options_.histogram_max_us) {}

PlannerThread::~PlannerThread() {
  request_stop();
  join();
}

Result<RtThreadReport> PlannerThread::start() {
  std::promise<Result<RtThreadReport>> setup;
  auto done = setup.get_future();
  thread_ = std::thread([this, &setup] {
    auto rep = setup_current_thread(options_.thread, options_.mode);
    const bool ok = rep.has_value();
    setup.set_value(std::move(rep));
    if (ok) run();
  });
  auto rep = done.get();
  if (!rep) join();
  return rep;
}

void PlannerThread::join() {
  if (thread_.joinable()) thread_.join();
}

PlannerStats PlannerThread::stats() const {
  PlannerStats s;
  s.steps = steps_.load();
  s.plans = plans_.load();
  s.failures = failures_.load();
  s.missed_deadlines = missed_.load();
  s.last_status = last_status_.load();
  s.goals_dropped = goals_dropped_.load();
  s.last_failure = last_failure_.load();
  s.horizons = horizons_sent_.load();
  s.horizons_dropped = horizons_dropped_.load();
  return s;
}

PlanStatus PlannerThread::step(std::int64_t now_ns) noexcept {
  steps_.fetch_add(1, std::memory_order_relaxed);
  if (goals_.update()) {
    goal_ = goals_.read();
    have_goal_ = true;
  }
  if (obstacles_.update()) obstacle_set_ = obstacles_.read();
  if (loop_.planner_snapshot(state_)) have_state_ = true;
  if (!have_state_) return PlanStatus::kNoGoal;
  // Motion authority: a goal the servo loop has cleared (e-stop, fault, hold, reset, cancel, a
  // newer jog) is dropped here, so it is never planned again.
  if (have_goal_ && goal_.stamp_ns < state_.goal_floor_ns) {
    have_goal_ = false;
    goals_dropped_.fetch_add(1, std::memory_order_relaxed);
    loop_.report_planner_failure(false);
  }

  PlannerInput in;
  in.now_ns = now_ns;
  in.state = &state_;
  in.goal = have_goal_ ? &goal_ : nullptr;
  in.obstacles = &obstacle_set_;
  const PlanStatus st = planner_.plan(in, plan_);
  last_status_.store(st, std::memory_order_relaxed);
  if ((st == PlanStatus::kOk || st == PlanStatus::kReached) && have_goal_) {
    plan_.seq = ++plan_seq_;
    if (plan_.stamp_ns == 0) plan_.stamp_ns = now_ns;
    plan_.goal_stamp_ns = goal_.stamp_ns;  // the goal this plan serves (never the clock)
    plan_.goal_seq = goal_.seq;
    loop_.submit_plan(plan_);
    loop_.report_planner_failure(false);
    plans_.fetch_add(1, std::memory_order_relaxed);
    publish_horizon(now_ns);
  } else if (st == PlanStatus::kFailed) {
    last_failure_.store(planner_.failure_reason(), std::memory_order_relaxed);
    failures_.fetch_add(1, std::memory_order_relaxed);
    loop_.report_planner_failure(true);
  }
  return st;
}

void PlannerThread::publish_horizon(std::int64_t now_ns) noexcept {
  if (!(options_.horizon_rate_hz > 0)) return;
  const auto period = static_cast<std::int64_t>(1e9 / options_.horizon_rate_hz);
  if (last_horizon_ns_ != 0 && now_ns - last_horizon_ns_ < period) return;
  if (!planner_.horizon(horizon_)) return;
  last_horizon_ns_ = now_ns;
  horizon_.stamp_ns = plan_.stamp_ns;
  horizon_.plan_seq = plan_.seq;
  horizon_.goal_seq = plan_.goal_seq;
  horizon_.dropped = horizons_dropped_.load(std::memory_order_relaxed);
  if (horizons_.try_push(horizon_)) {
    horizons_sent_.fetch_add(1, std::memory_order_relaxed);
  } else {
    horizons_dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

void PlannerThread::run() noexcept {
  const auto period = static_cast<std::int64_t>(1e9 / options_.rate_hz);
  realtime::PeriodicTimer timer(period, realtime::monotonic_ns() + period);
  while (!stop_.load(std::memory_order_acquire)) {
    timer.wait();
    const std::int64_t t0 = realtime::monotonic_ns();
    step(t0);
    const std::int64_t t1 = realtime::monotonic_ns();
    plan_time_.record_ns(t1 - t0);
    if (t1 - t0 > period) missed_.fetch_add(1, std::memory_order_relaxed);
    timer.advance(t1);
  }
}

}  // namespace sai::rt
