// Monotonic time in nanoseconds, absolute sleeps, and PeriodicTimer for fixed-rate loops.
//
// Promises:
//  * monotonic_ns() reads CLOCK_MONOTONIC (never jumps with wall-clock changes); no allocation.
//  * sleep_until_ns() sleeps on an absolute CLOCK_MONOTONIC deadline (TIMER_ABSTIME), so a
//    loop built on it does not drift; signals (EINTR) are retried. Returns 0 or an errno value.
//  * PeriodicTimer keeps the phase of its deadlines: every deadline is start + k*period for an
//    integer k >= 0. On an overrun of a whole period or more it skips the missed periods and
//    counts them (DESIGN.md §3), instead of firing a burst of late cycles.
//  * PeriodicTimer's clock and sleep are injectable (TimerClock, or the now_ns arguments), so
//    tests drive it deterministically without sleeping. No allocation, no locks.
#pragma once

#include <cstdint>
#include <ctime>

#include "shared/error.hpp"

namespace sai::realtime {

inline constexpr std::int64_t kNsPerSecond = 1'000'000'000;

// CLOCK_MONOTONIC in ns.
std::int64_t monotonic_ns() noexcept;

// ns -> timespec with tv_nsec in [0, 1e9) (floor division, so negative ns work too).
timespec to_timespec(std::int64_t ns) noexcept;
// timespec -> ns (no overflow check: valid for |t| < ~292 years).
std::int64_t to_ns(const timespec& ts) noexcept;

// Sleeps until CLOCK_MONOTONIC >= abs_ns (returns at once if it is already past). Retries on
// EINTR. Returns 0 on success or the error number from clock_nanosleep (e.g. EINVAL).
int sleep_until_ns(std::int64_t abs_ns) noexcept;

// The time source a PeriodicTimer uses. Defaults to the real clock; tests substitute fakes.
struct TimerClock {
  std::int64_t (*now_ns)() noexcept = &monotonic_ns;
  int (*sleep_until_ns)(std::int64_t abs_ns) noexcept = &realtime::sleep_until_ns;
};

// Fixed-period deadline generator for a loop:
//   PeriodicTimer timer(kPeriodNs, monotonic_ns());
//   for (;;) { latency.record_ns(timer.wait()); work(); overruns += timer.advance(); }
// The first deadline is start_ns itself (k = 0).
class PeriodicTimer {
 public:
  // Precondition: period_ns > 0 (values below 1 are raised to 1; use create() to validate).
  PeriodicTimer(std::int64_t period_ns, std::int64_t start_ns, TimerClock clock = {}) noexcept;

  // Validating factory: kInvalidArgument if period_ns <= 0.
  static sai::Result<PeriodicTimer> create(std::int64_t period_ns, std::int64_t start_ns,
                                           TimerClock clock = {});

  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t start_ns() const noexcept { return start_ns_; }
  std::int64_t next_deadline() const noexcept { return deadline_; }

  // Sleeps until next_deadline() and returns the wake-up latency now - deadline in ns (>= 0
  // with a real clock; negative only if the injected sleep returns early). If the sleep
  // itself fails (it cannot, for a valid deadline) the error number is kept in last_error().
  std::int64_t wait() noexcept;

  // Moves the deadline on by one period. If that deadline has already passed (now > deadline),
  // the missed periods are skipped, keeping the phase: the new deadline is the first
  // start + k*period >= now, so the next wait() sleeps rather than starting a late cycle at
  // once (cyclictest does the same). Returns how many periods were skipped (0 normally). The
  // first form reads the timer's clock.
  std::int64_t advance() noexcept;
  std::int64_t advance(std::int64_t now_ns) noexcept;

  // Total periods skipped by advance() since construction.
  std::uint64_t skipped_total() const noexcept { return skipped_total_; }
  // Error number of the last failed sleep (0 if none).
  int last_error() const noexcept { return last_error_; }

 private:
  std::int64_t period_ns_;
  std::int64_t start_ns_;
  std::int64_t deadline_;
  std::uint64_t skipped_total_ = 0;
  int last_error_ = 0;
  TimerClock clock_;
};

}  // namespace sai::realtime
