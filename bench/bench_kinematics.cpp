// Kinematics micro-benchmarks: FK, FK + end-effector Jacobian, FK + Jacobian + quaternion
// Jacobian (the per-step work of the NMPC-MP model, eq. 4.39-4.43), on the Jaco2 and Panda models.
#include <array>
#include <cstdlib>
#include <iostream>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "shared/kinematics/chain.hpp"
#include "shared/math/quaternion.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

using namespace sai;

const robot::ArmModel& arm(const std::string& name) {
  static robot::RobotModel jaco2;
  static robot::RobotModel panda;
  robot::RobotModel& m = name == "jaco2" ? jaco2 : panda;
  if (m.arms.empty()) {
    auto loaded = robot::load_robot(std::string(SAI_CONFIG_DIR) + "/robots/" + name + ".yaml");
    if (!loaded) {
      std::cerr << loaded.error().message << "\n";
      std::exit(1);
    }
    m = std::move(*loaded);
  }
  return m.arms.front();
}

// A ring of random configurations so that branch prediction cannot learn one input.
std::array<std::array<double, 7>, 64> configs() {
  std::array<std::array<double, 7>, 64> out{};
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (auto& q : out) {
    for (double& x : q) x = u(rng);
  }
  return out;
}

void bm_fk(benchmark::State& state, const char* name) {
  const kinematics::Chain& chain = arm(name).chain;
  const auto qs = configs();
  kinematics::ChainState s;
  size_t i = 0;
  for (auto _ : state) {
    chain.forward(qs[i++ & 63], s);
    benchmark::DoNotOptimize(s.ee);
  }
}

void bm_fk_jacobian(benchmark::State& state, const char* name) {
  const kinematics::Chain& chain = arm(name).chain;
  const auto qs = configs();
  kinematics::ChainState s;
  kinematics::Jacobian6 j;
  size_t i = 0;
  for (auto _ : state) {
    chain.forward(qs[i++ & 63], s);
    chain.ee_jacobian(s, j);
    benchmark::DoNotOptimize(j.data());
  }
}

void bm_fk_jacobian_quat(benchmark::State& state, const char* name) {
  const kinematics::Chain& chain = arm(name).chain;
  const auto qs = configs();
  kinematics::ChainState s;
  kinematics::Jacobian6 j;
  kinematics::JacobianQuat jq;
  size_t i = 0;
  for (auto _ : state) {
    chain.forward(qs[i++ & 63], s);
    chain.ee_jacobian(s, j);
    const Eigen::Quaterniond xi = math::quaternion_from_rotation(s.ee.linear());
    kinematics::Chain::quaternion_jacobian(xi, j, jq);
    benchmark::DoNotOptimize(jq.data());
  }
}

BENCHMARK_CAPTURE(bm_fk, jaco2, "jaco2");
BENCHMARK_CAPTURE(bm_fk, panda, "panda");
BENCHMARK_CAPTURE(bm_fk_jacobian, jaco2, "jaco2");
BENCHMARK_CAPTURE(bm_fk_jacobian, panda, "panda");
BENCHMARK_CAPTURE(bm_fk_jacobian_quat, jaco2, "jaco2");
BENCHMARK_CAPTURE(bm_fk_jacobian_quat, panda, "panda");

}  // namespace

BENCHMARK_MAIN();
