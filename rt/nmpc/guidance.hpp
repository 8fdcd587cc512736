// Global guidance for NMPC-MP (issue 20 §4): when the local planner stalls (the progress monitor
// in nmpc_planner.hpp), a global joint-space planner -- OMPL RRT-Connect or BIT* -- plans a
// collision-free path on the same geometry (the arm's bodies against the obstacle set, the
// robot's static boxes, extra geometry and the other arms, ClearanceMonitor, with clearance
// >= TH + inner_margin, and the arm's self-collision pairs), in a thread of its own at normal
// priority. NMPC-MP then tracks the path as a sequence of intermediate goals (the waypoints' end-
// effector poses plus a joint-space pull) with all its hard constraints, so it still reacts to
// moving obstacles.
// Deterministic: the sampler and the planner are seeded per request (seed, request id), the
// search stops at the first exact solution or after max_checks state-validity checks (an
// evaluation budget), the path is shortened by a deterministic greedy shortcut. timeout_s is a
// wall-clock safety cap only (a request that hits it fails with "timeout"). When the answer
// arrives is wall-clock in sai-rt (the worker runs beside the planner thread); `lockstep`
// (benchmarks and tests only, never sai-rt) makes the planner wait for the answer in the step
// that asked, so a closed-loop run on a virtual clock is bit-identical.
//
// Real-time hand-off (DESIGN.md §3): the planner thread calls request() and poll(), which only
// copy into / out of preallocated triple buffers and touch an atomic; they never lock, wait or
// allocate. The worker thread does all allocation (OMPL, IK, the path). OMPL is linked into
// sai_rt, but only this worker thread runs it.
// Goal configuration: damped least-squares IK on the goal pose from the start and from seeded
// random restarts (deterministic per request), the first collision-free solution.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/plan/targets.hpp"
#include "shared/realtime/triple_buffer.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

enum class GlobalPlannerKind : int { kRrtConnect = 0, kBitStar = 1 };
const char* to_string(GlobalPlannerKind k);

struct GuidanceOptions {
  GlobalPlannerKind planner = GlobalPlannerKind::kRrtConnect;
  double timeout_s = 1.0;           // wall-clock safety cap per request
  long max_checks = 200000;         // state-validity checks per request (the deterministic budget)
  std::uint32_t seed = 1;           // OMPL sampler / planner seed (xor the request id)
  bool lockstep = false;            // benchmarks / tests only: the planner waits for each answer
  double clearance = 0.03;          // m, sd a path state keeps (TH + inner_margin)
  double waypoint_step = 0.25;      // rad, max joint change between consecutive waypoints
  double check_resolution = 0.002;  // OMPL motion-check resolution (fraction of the space extent)
  int ik_restarts = 40;
  bool orientation = true;  // the goal configuration matches the goal orientation too
  // Called in the worker thread before each request is planned (tests hold the worker here to
  // show that the planner thread does not wait for it). Empty: none.
  std::function<void(std::uint64_t)> on_plan_start;
};

inline constexpr int kMaxGuidanceWaypoints = 64;

struct GuidanceRequest {
  std::uint64_t id = 0;
  int arms = 1;
  std::array<hal::JointArray, 2> q{};  // q[arm] (the planning arm's start, the others' now)
  GoalPose goal{};
  ObstacleSet obstacles{};
  double age_s = 0.0;  // obstacles' age at the request (their poses are predicted to it)
};

struct GuidancePath {
  std::uint64_t id = 0;  // the request it answers
  bool ok = false;
  int count = 0;  // waypoints, the last one is the goal configuration
  std::array<hal::JointArray, kMaxGuidanceWaypoints> q{};
  double plan_ms = 0.0;  // wall time of the request (IK + planning)
  long checks = 0;       // state-validity checks it used
  char reason[48] = {};  // why it failed ("", "goal-ik", "budget", "timeout", "start-in-collision")
};

// Damped least-squares IK from q (in place, joint limits respected); true if it converged.
bool solve_ik(const robot::ArmModel& arm, const GoalPose& goal, bool orientation,
              std::vector<double>& q);

// The joint-space box a global planner searches between qs and qg: each joint's limits, and for a
// continuous joint one turn (pi) beyond the span of qs and qg on either side.
void joint_search_box(const robot::ArmModel& arm, const std::vector<double>& qs,
                      const std::vector<double>& qg, std::vector<double>& low,
                      std::vector<double>& high);

// The options sai-rt runs an arm's guidance with (NmpcParams: guidance_checks, guidance_timeout_s;
// clearance TH + inner_margin; RRT-Connect; the goal orientation counts; answers asynchronous).
GuidanceOptions guidance_options(const NmpcParams& params, int arm);

class GlobalGuidance {
 public:
  // Plans for robot.arms[arm]; starts the worker thread (allocates) at normal priority
  // (SCHED_OTHER, whatever the creating thread's policy); the destructor stops and joins it.
  // `robot` must outlive this.
  GlobalGuidance(const robot::RobotModel& robot, int arm, GuidanceOptions options);
  ~GlobalGuidance();
  // Stops and joins the worker (a request being planned finishes first); idempotent. After it,
  // requests are no longer answered. sai-rt calls it right after joining the planner thread.
  void stop();
  GlobalGuidance(const GlobalGuidance&) = delete;
  GlobalGuidance& operator=(const GlobalGuidance&) = delete;

  // Before the first request (allocates): extra static geometry (the planner's meshes).
  void add_static_geometry(const StaticGeometry& g);

  // Planner thread; wait-free, allocation-free. Asks for a path from q to goal around obstacles
  // (the newest request wins); returns its id.
  std::uint64_t request(std::span<const hal::JointArray> q, const GoalPose& goal,
                        const ObstacleSet& obstacles, double age_s) noexcept;
  // Planner thread; wait-free, allocation-free. The newest finished path (id 0 before any).
  const GuidancePath& poll() noexcept;
  // Any thread: a request is being planned or waits to be.
  bool busy() const noexcept {
    return done_.load(std::memory_order_acquire) < asked_.load(std::memory_order_acquire);
  }
  // Tests and benchmarks (not the planner thread): wait until the worker has answered every
  // request made so far.
  void wait_idle() const;
  // Any thread (status reports): requests planned so far, and how many of them found a path.
  std::uint64_t planned() const noexcept { return planned_.load(std::memory_order_relaxed); }
  std::uint64_t found() const noexcept { return found_.load(std::memory_order_relaxed); }
  const GuidanceOptions& options() const { return options_; }
  int arm() const { return arm_; }

 private:
  void run();
  void plan_one(const GuidanceRequest& r, GuidancePath& out);

  const robot::RobotModel& robot_;
  int arm_;
  GuidanceOptions options_;
  std::vector<StaticGeometry> extras_;
  realtime::TripleBuffer<GuidanceRequest> requests_;
  realtime::TripleBuffer<GuidancePath> paths_;
  std::atomic<std::uint64_t> asked_{0};
  std::atomic<std::uint64_t> done_{0};
  std::atomic<int> kick_{0};  // futex word the worker waits on (notify: no lock, no allocation)
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> planned_{0};
  std::atomic<std::uint64_t> found_{0};
  std::unique_ptr<GuidancePath> scratch_;
  std::thread worker_;
};

}  // namespace sai::rt::nmpc
