// NMPC-MP micro-benchmarks (issue 3 §4): FK + Jacobians over the horizon, cost + gradient,
// constraints + gradient, one SQP iteration, a whole plan step cold vs warm; evaluation
// benchmarks for 1, 2 and 4 worker threads. Jaco2, Table 4.2 horizons (ph 20, ch 10), one sphere
// near the path.
#include <benchmark/benchmark.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "shared/robot/robot_model.hpp"
#include "tests/support/nmpc_access.hpp"

namespace {

using namespace sai;

struct Fixture {
  robot::RobotModel robot;
  rt::GoalPose goal;
  rt::ObstacleSet obstacles;
  rt::ServoSnapshot state;
  explicit Fixture() {
    robot = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    const auto& arm = robot.arms[0];
    kinematics::ChainState fk;
    arm.chain.forward(arm.home, fk);
    const Eigen::Vector3d e = fk.ee.translation();
    const Eigen::Quaterniond q(fk.ee.linear());
    goal.position = {e.x(), e.y() - 0.3, e.z()};
    goal.orientation = {q.w(), q.x(), q.y(), q.z()};
    obstacles.count = 1;
    obstacles.items[0].shape = rt::ObstacleShape::kSphere;
    obstacles.items[0].position = {e.x(), e.y() - 0.15, e.z() + 0.12};
    obstacles.items[0].size = {0.05, 0, 0};
    state.dof = 7;
    for (std::size_t j = 0; j < 7; ++j) state.position[j] = arm.home[j];
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

std::unique_ptr<rt::nmpc::NmpcPlanner> make(int threads, int iterations = 20) {
  rt::nmpc::NmpcParams p;
  p.threads = threads;
  p.max_iterations = iterations;
  p.time_budget_ms = 0;
  return std::make_unique<rt::nmpc::NmpcPlanner>(fixture().robot, 0, p);
}

void prepare(rt::nmpc::NmpcPlanner& pl, std::vector<double>& u) {
  auto& f = fixture();
  const auto& arm = f.robot.arms[0];
  u.assign(static_cast<std::size_t>(pl.variables()), 0.0);
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = (i % 7 == 0) ? -0.3 : 0.05;
  rt::nmpc::NmpcPlannerTestAccess(pl).prepare(arm.home, std::vector<double>(7, 0.0), f.goal,
                                              f.obstacles, 0, u);
}

void prepare_with(rt::nmpc::NmpcPlanner& pl, const std::vector<double>& u) {
  auto& f = fixture();
  const auto& arm = f.robot.arms[0];
  rt::nmpc::NmpcPlannerTestAccess(pl).prepare(arm.home, std::vector<double>(7, 0.0), f.goal,
                                              f.obstacles, 0, u);
}

void BM_FkJacobiansHorizon(benchmark::State& st) {
  const auto& arm = fixture().robot.arms[0];
  kinematics::ChainState fk;
  kinematics::Jacobian6 j(6, 7);
  kinematics::JacobianQuat jq(4, 7);
  std::vector<double> q = arm.home;
  for (auto _ : st) {
    for (int i = 0; i <= 20; ++i) {
      q[0] = 0.01 * i;
      arm.chain.forward(q, fk);
      arm.chain.ee_jacobian(fk, j);
      kinematics::Chain::quaternion_jacobian(Eigen::Quaterniond(fk.ee.linear()), j, jq);
    }
    benchmark::DoNotOptimize(jq.data());
  }
}
BENCHMARK(BM_FkJacobiansHorizon);

void BM_CostGradient(benchmark::State& st) {
  auto pl = make(static_cast<int>(st.range(0)));
  std::vector<double> u;
  prepare(*pl, u);
  std::vector<double> g(u.size());
  double k = 0;
  for (auto _ : st) {
    u[1] = 1e-6 * (k += 1);  // defeat the evaluation cache
    benchmark::DoNotOptimize(rt::nmpc::NmpcPlannerTestAccess(*pl).cost(u.data(), g.data()));
  }
}
BENCHMARK(BM_CostGradient)->Arg(1)->Arg(2)->Arg(4)->UseRealTime();

void BM_ConstraintsGradient(benchmark::State& st) {
  auto pl = make(static_cast<int>(st.range(0)));
  std::vector<double> u;
  prepare(*pl, u);
  const int m = std::max(1, rt::nmpc::NmpcPlannerTestAccess(*pl).num_constraints());
  std::vector<double> g(static_cast<std::size_t>(m));
  std::vector<double> jac(static_cast<std::size_t>(m * pl->variables()));
  double k = 0;
  for (auto _ : st) {
    u[1] = 1e-6 * (k += 1);
    rt::nmpc::NmpcPlannerTestAccess(*pl).constraints(u.data(), g.data(), jac.data());
    benchmark::DoNotOptimize(g.data());
  }
  st.counters["constraints"] = rt::nmpc::NmpcPlannerTestAccess(*pl).num_constraints();
}
BENCHMARK(BM_ConstraintsGradient)->Arg(1)->Arg(2)->Arg(4)->UseRealTime();

void BM_OneSqpIteration(benchmark::State& st) {
  auto pl = make(1, 1);
  std::vector<double> u;
  prepare(*pl, u);
  std::vector<double> x(u.size());
  double k = 0;
  for (auto _ : st) {
    st.PauseTiming();
    u[1] = 1e-6 * (k += 1);  // a fresh problem each time (no cached evaluation)
    prepare_with(*pl, u);
    st.ResumeTiming();
    benchmark::DoNotOptimize(rt::nmpc::NmpcPlannerTestAccess(*pl).solve(x.data()));
  }
}
BENCHMARK(BM_OneSqpIteration);

void BM_PlanStep(benchmark::State& st) {
  const bool warm = st.range(0) != 0;
  auto pl = make(static_cast<int>(st.range(1)));
  auto& f = fixture();
  rt::PlannerInput in;
  in.state = &f.state;
  in.goal = &f.goal;
  in.obstacles = &f.obstacles;
  rt::Plan out;
  std::int64_t now = 1'000'000'000;
  in.now_ns = now;
  pl->plan(in, out);
  double evals = 0;
  double n = 0;
  for (auto _ : st) {
    if (!warm) pl->reset();
    in.now_ns = (now += 10'000'000);
    benchmark::DoNotOptimize(pl->plan(in, out));
    evals += pl->last_stats().evaluations;
    n += 1;
  }
  st.counters["evaluations"] = n > 0 ? evals / n : 0;
}
BENCHMARK(BM_PlanStep)
    ->ArgNames({"warm", "threads"})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({0, 2})
    ->Args({1, 2})
    ->Args({0, 4})
    ->Args({1, 4})
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
