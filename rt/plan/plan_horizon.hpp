// PlannedHorizon: the planned horizon of one arm's last accepted plan (issue 19 §2), what the
// planner thread hands the comms thread for the PlanHorizon telemetry (docs/protocol.md "Planned
// horizon"). Fixed size and trivially copyable (an SpscQueue element): at most kMaxHorizonPoints
// points of the rollout, decimated by the planner (every k-th horizon step and the last).
#pragma once

#include <array>
#include <cstdint>

#include "hal/types.hpp"

namespace sai::rt {

inline constexpr int kMaxHorizonPoints = 20;

struct HorizonPoint {
  double t_s = 0.0;            // s after the plan's stamp
  hal::JointArray q{};         // joint positions of the rollout, rad
  std::array<double, 3> ee{};  // end-effector position, world frame, m
  double stage_cost = 0.0;     // e^T Q e (pose error weighted by Q_pos / Q_quat)
  double clearance = 0.0;      // min signed distance capsules-obstacles, m (has_clearance)
};

struct PlannedHorizon {
  int dof = 0;
  int count = 0;          // points used
  int horizon_steps = 0;  // the planner's horizon before decimation
  std::array<HorizonPoint, kMaxHorizonPoints> points{};
  bool has_clearance = false;  // false: no obstacles (clearances left 0)
  double cost = 0.0;           // stage costs e^T Q e summed over every horizon step 0..ph
  // The independent plan check's minimum signed distance over its samples after the start
  // (has_clearance; exact within TH + 5 cm, a lower bound beyond).
  double min_clearance = 0.0;
  double solve_ms = 0.0;
  // Filled by the PlannerThread.
  std::int64_t stamp_ns = 0;  // the plan's origin (its planning step)
  std::uint64_t plan_seq = 0;
  std::uint64_t goal_seq = 0;
  std::uint64_t dropped = 0;  // horizons of this arm dropped at the full queue before this one
};

// Which horizon steps 0..ph a horizon of at most kMaxHorizonPoints shows: every `stride`-th
// step below ph, then ph.
inline int horizon_stride(int ph) noexcept {
  return ph <= 0 ? 1 : (ph + kMaxHorizonPoints - 2) / (kMaxHorizonPoints - 1);
}

}  // namespace sai::rt
