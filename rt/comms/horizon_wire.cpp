#include "rt/comms/horizon_wire.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt {

void horizon_to_wire(const PlannedHorizon& h, const std::string& arm, const char* planner,
                     v1::PlanHorizon& out) {
  out.Clear();
  out.set_arm(arm);
  out.set_planner(planner != nullptr ? planner : "");
  out.set_stamp_ns(static_cast<std::uint64_t>(std::max<std::int64_t>(0, h.stamp_ns)));
  out.set_plan_seq(h.plan_seq);
  out.set_goal_seq(h.goal_seq);
  out.set_horizon_steps(static_cast<std::uint32_t>(std::max(0, h.horizon_steps)));
  out.set_cost(std::isfinite(h.cost) ? h.cost : 0.0);
  out.set_solve_ms(std::isfinite(h.solve_ms) ? h.solve_ms : 0.0);
  out.set_dropped(h.dropped);
  bool clearance = h.has_clearance && std::isfinite(h.min_clearance);
  const int n = std::clamp(h.count, 0, kMaxHorizonPoints);
  const int dof = std::clamp(h.dof, 0, hal::kMaxJoints);
  for (int k = 0; k < n && clearance; ++k) {
    clearance = std::isfinite(h.points[static_cast<std::size_t>(k)].clearance);
  }
  out.set_has_clearance(clearance);
  if (clearance) out.set_min_clearance(h.min_clearance);
  for (int k = 0; k < n; ++k) {
    const auto& p = h.points[static_cast<std::size_t>(k)];
    auto* w = out.add_points();
    w->set_t_s(p.t_s);
    for (int j = 0; j < dof; ++j) w->add_position(p.q[static_cast<std::size_t>(j)]);
    w->mutable_ee()->set_x(p.ee[0]);
    w->mutable_ee()->set_y(p.ee[1]);
    w->mutable_ee()->set_z(p.ee[2]);
    w->set_stage_cost(p.stage_cost);
    if (clearance) w->set_clearance(p.clearance);
  }
}

}  // namespace sai::rt
