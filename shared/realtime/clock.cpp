#include "shared/realtime/clock.hpp"

#include <cerrno>
#include <string>

namespace sai::realtime {

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return to_ns(ts);
}

timespec to_timespec(std::int64_t ns) noexcept {
  std::int64_t sec = ns / kNsPerSecond;
  std::int64_t rem = ns % kNsPerSecond;
  if (rem < 0) {
    rem += kNsPerSecond;
    --sec;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(sec);
  ts.tv_nsec = static_cast<long>(rem);
  return ts;
}

std::int64_t to_ns(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerSecond +
         static_cast<std::int64_t>(ts.tv_nsec);
}

int sleep_until_ns(std::int64_t abs_ns) noexcept {
  const timespec deadline = to_timespec(abs_ns);
  for (;;) {
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr);
    if (rc != EINTR) return rc;  // absolute deadline: retrying after a signal cannot drift
  }
}

PeriodicTimer::PeriodicTimer(std::int64_t period_ns, std::int64_t start_ns,
                             TimerClock clock) noexcept
    : period_ns_(period_ns < 1 ? 1 : period_ns),
      start_ns_(start_ns),
      deadline_(start_ns),
      clock_(clock) {}

sai::Result<PeriodicTimer> PeriodicTimer::create(std::int64_t period_ns, std::int64_t start_ns,
                                                 TimerClock clock) {
  if (period_ns <= 0) {
    return sai::make_error(sai::ErrorCode::kInvalidArgument,
                           "PeriodicTimer: period_ns " + std::to_string(period_ns) +
                               " must be > 0 (e.g. 1000000 for a 1 kHz loop)");
  }
  return PeriodicTimer(period_ns, start_ns, clock);
}

std::int64_t PeriodicTimer::wait() noexcept {
  const int rc = clock_.sleep_until_ns(deadline_);
  if (rc != 0) last_error_ = rc;
  return clock_.now_ns() - deadline_;
}

std::int64_t PeriodicTimer::advance() noexcept { return advance(clock_.now_ns()); }

std::int64_t PeriodicTimer::advance(std::int64_t now_ns) noexcept {
  deadline_ += period_ns_;
  const std::int64_t behind = now_ns - deadline_;
  if (behind <= 0) return 0;
  // Missed: skip to the first deadline at or after now (as cyclictest does), keeping the phase.
  const std::int64_t skipped = (behind + period_ns_ - 1) / period_ns_;
  deadline_ += skipped * period_ns_;
  skipped_total_ += static_cast<std::uint64_t>(skipped);
  return skipped;
}

}  // namespace sai::realtime
