#include "rt/plan/fault_injecting_planner.hpp"

namespace sai::rt {

FaultInjectingPlanner::FaultInjectingPlanner(std::unique_ptr<Planner> inner,
                                             std::vector<InjectionWindow> windows,
                                             std::function<std::int64_t()> first_motion_ns)
    : inner_(std::move(inner)),
      windows_(std::move(windows)),
      first_motion_ns_(std::move(first_motion_ns)) {}

PlanStatus FaultInjectingPlanner::plan(const PlannerInput& in, Plan& out) noexcept {
  const std::int64_t t0 = first_motion_ns_ ? first_motion_ns_() : 0;
  if (t0 != 0) {
    const std::int64_t t = in.now_ns - t0;
    for (const auto& w : windows_) {
      if (t >= w.start_ns && t < w.end_ns) {
        injected_.fetch_add(1, std::memory_order_relaxed);
        injected_last_ = true;
        return PlanStatus::kFailed;
      }
    }
  }
  injected_last_ = false;
  return inner_->plan(in, out);
}

}  // namespace sai::rt
