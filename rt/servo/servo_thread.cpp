#include "rt/servo/servo_thread.hpp"

#include <algorithm>
#include <future>

#include "shared/realtime/clock.hpp"

namespace sai::rt {

ServoThread::ServoThread(std::vector<ServoLoop*> loops, ServoThreadOptions options)
    : loops_(std::move(loops)),
      options_(std::move(options)),
      period_ns_(static_cast<std::int64_t>(1e9 / options_.rate_hz)),
      wakeup_(options_.histogram_max_us),
      exec_(options_.histogram_max_us) {}

ServoThread::~ServoThread() {
  request_stop();
  join();
}

Result<RtThreadReport> ServoThread::start() {
  std::promise<Result<RtThreadReport>> setup;
  auto setup_done = setup.get_future();
  running_.store(true);
  thread_ = std::thread([this, &setup] {
    auto rep = setup_current_thread(options_.thread, options_.mode);
    const bool ok = rep.has_value();
    setup.set_value(std::move(rep));
    if (ok) run();
    running_.store(false);
  });
  auto rep = setup_done.get();
  if (!rep) join();
  return rep;
}

void ServoThread::request_stop() noexcept {
  for (auto* l : loops_) l->request_shutdown();
  stop_.store(true, std::memory_order_release);
}

void ServoThread::join() {
  if (thread_.joinable()) thread_.join();
}

void ServoThread::run() noexcept {
  start_ns_ = realtime::monotonic_ns() + period_ns_;
  realtime::PeriodicTimer timer(period_ns_, start_ns_);
  std::int64_t stop_deadline = 0;
  bool forcing = false;
  while (true) {
    last_deadline_.store(timer.next_deadline(), std::memory_order_relaxed);
    const std::int64_t latency = timer.wait();
    wakeup_.record_ns(latency);
    const std::int64_t t0 = realtime::monotonic_ns();
    for (auto* l : loops_) l->step(t0);
    const std::int64_t t1 = realtime::monotonic_ns();
    exec_.record_ns(t1 - t0);
    cycles_.fetch_add(1, std::memory_order_relaxed);
    const auto skipped = timer.advance(t1);
    if (skipped > 0)
      overruns_.fetch_add(static_cast<std::uint64_t>(skipped), std::memory_order_relaxed);

    if (stop_.load(std::memory_order_acquire)) {
      if (stop_deadline == 0) {
        stop_deadline = t1 + static_cast<std::int64_t>(options_.stop_timeout_s * 1e9);
      }
      bool all_stopped = true;
      for (auto* l : loops_) all_stopped = all_stopped && l->stopped();
      if (all_stopped) break;
      if (t1 > stop_deadline) {
        if (forcing) break;  // a second timeout: the HAL is disabled below regardless
        // Still moving after the stop timeout: brake at the full acc_max rather than leave a
        // moving arm behind, for at most another timeout (at least 2 s: enough from vel_max).
        forcing = true;
        forced_stops_.fetch_add(1, std::memory_order_relaxed);
        for (auto* l : loops_) l->force_stop();
        const double more_s = std::max(options_.stop_timeout_s, 2.0);
        stop_deadline = t1 + static_cast<std::int64_t>(more_s * 1e9);
      }
    }
  }
  // Every exit leaves the drives disabled.
  for (auto* l : loops_) l->disable_hal();
}

ServoTiming ServoThread::timing() const {
  ServoTiming t;
  t.wakeup = wakeup_.summary();
  t.exec = exec_.summary();
  t.cycles = cycles_.load();
  t.overruns = overruns_.load();
  return t;
}

}  // namespace sai::rt
