// FaultInjectingPlanner: planner-failure injection around any Planner (sai-rt --inject
// planner_fail@T[+D][:ARM], docs/safety.md "Fault campaign"). While a window is active, plan()
// reports kFailed without calling the inner planner, exactly as a failed NMPC step does, so the
// planner thread and the servo loop take their real failure paths. Windows count from the
// arm's first motion, read from an atomic set by the HAL side (hal::fault::FaultTrigger). RT-safe:
// no allocation, no locks.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "rt/plan/planner.hpp"

namespace sai::rt {

struct InjectionWindow {
  std::int64_t start_ns = 0;  // after the first motion
  std::int64_t end_ns = 0;
};

class FaultInjectingPlanner : public Planner {
 public:
  // `first_motion_ns` reads 0 until the arm first moved.
  FaultInjectingPlanner(std::unique_ptr<Planner> inner, std::vector<InjectionWindow> windows,
                        std::function<std::int64_t()> first_motion_ns);

  PlanStatus plan(const PlannerInput& in, Plan& out) noexcept override;
  const char* name() const noexcept override { return inner_->name(); }
  const char* failure_reason() const noexcept override {
    return injected_last_ ? "injected" : inner_->failure_reason();
  }
  // The inner planner's horizon, unless this step was injected (no plan, no horizon).
  bool horizon(PlannedHorizon& out) noexcept override {
    return !injected_last_ && inner_->horizon(out);
  }
  Planner& inner() { return *inner_; }
  std::uint64_t injected() const { return injected_.load(std::memory_order_relaxed); }

 private:
  std::unique_ptr<Planner> inner_;
  std::vector<InjectionWindow> windows_;
  std::function<std::int64_t()> first_motion_ns_;
  std::atomic<std::uint64_t> injected_{0};
  bool injected_last_ = false;
};

}  // namespace sai::rt
