// Fault injection schedule (docs/safety.md "Fault campaign"): what `sai-rt --inject
// KIND@T[+D][:ARM]` parses. T and D are seconds; T counts from the arm's first motion (the first
// non-zero joint-velocity command written to its HAL), so a fault always meets a moving arm
// however long start-up took. Without +D the fault lasts until the process ends. Without :ARM it
// applies to every arm.
//   read_error      HAL reads fail (kIoError); the plant keeps moving
//   frozen_encoder  positions and velocities freeze at their last values; stamps keep advancing
//   nan_sensor      joint 0's position and velocity read NaN
//   write_dropped   the drive does not acknowledge: write() returns kTimeout, command not applied
//   planner_fail    the arm's planner reports failure (no new plan) -- injected around the
//                   planner by the planner thread's FaultInjectingPlanner, not in the HAL
// FaultTrigger is the shared time reference: the HAL decorator sets it on the first motion, the
// planner decorator reads it. Lock-free; no allocation after construction.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::hal::fault {

enum class FaultKind : std::uint8_t {
  kReadError,
  kFrozenEncoder,
  kNanSensor,
  kWriteDropped,
  kPlannerFail,
};

const char* to_string(FaultKind k);

struct FaultSpec {
  FaultKind kind = FaultKind::kReadError;
  double at_s = 0.0;         // after the first motion
  double duration_s = -1.0;  // < 0: until the end
  std::string arm;           // empty: every arm
  bool hal() const { return kind != FaultKind::kPlannerFail; }
  std::string describe() const;
};

// "read_error@0.5+0.2:right" -> FaultSpec; errors name the part that was wrong and the kinds.
Result<FaultSpec> parse_fault_spec(const std::string& text);

// The active window of one spec in the RT threads' terms.
struct FaultWindow {
  FaultKind kind = FaultKind::kReadError;
  std::int64_t start_ns = 0;  // after the trigger
  std::int64_t end_ns = 0;    // after the trigger; INT64_MAX: never ends
};

FaultWindow to_window(const FaultSpec& spec);

// The first-motion time of one arm (CLOCK_MONOTONIC ns; 0 until it happened).
class FaultTrigger {
 public:
  void arm_at(std::int64_t now_ns) noexcept {
    std::int64_t expected = 0;
    t0_.compare_exchange_strong(expected, now_ns, std::memory_order_acq_rel);
  }
  std::int64_t t0() const noexcept { return t0_.load(std::memory_order_acquire); }
  // True when a window of `kind` in `windows` covers now_ns.
  static bool active(const std::vector<FaultWindow>& windows, FaultKind kind, std::int64_t t0,
                     std::int64_t now_ns) noexcept;

 private:
  std::atomic<std::int64_t> t0_{0};
};

}  // namespace sai::hal::fault
