// PBF solver throughput: particle-steps per second (one substep of one particle) at the
// cup-scale defaults (5 mm spacing, h = 10 mm, 2 ms substep, 4 iterations) for 2 000, 5 000 and
// 20 000 particles on 1 and 2 threads. The scene is the pour itself: the source cup tilting at
// 40 deg/s over the bowl, so neighbour search, collisions and the free stream all count.
// Counter `psteps_per_s` = particles x substeps / wall second; `rt_factor` = simulated seconds
// per wall second; `cpu_ns_per_pstep` = process CPU time (every thread) per particle-step, the
// figure that a shared machine disturbs least; `x_splishsplash` = psteps_per_s / 0.35 M, the
// SPlisHSPlasH PBF figure issue 16 gives for this machine (not measured here).
// Reports only (DESIGN.md §8): nothing here asserts on timing.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <ctime>

#include <unistd.h>
#include <numbers>

#include "sim/liquid/liquid_profile.hpp"
#include "sim/pour/pour_scene.hpp"

namespace {

using namespace sai::sim;

constexpr double kSplishSplashPsteps = 0.35e6;  // issue 16 §2, SPlisHSPlasH PBF on this machine

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void BM_PbfPour(benchmark::State& state) {
  const int particles = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const char* env = std::getenv("SAI_CONFIG_DIR");  // override (e.g. a copied tree)
  auto water = liquid::load_liquid_named(env != nullptr ? env : SAI_CONFIG_DIR, "water");
  if (!water) {
    state.SkipWithError(water.error().message.c_str());
    return;
  }
  pour::SceneConfig cfg;
  cfg.particles = particles;
  cfg.solver.threads = threads;
  if (particles > 3000) {  // bigger containers for the bigger fills
    const double scale = std::cbrt(particles / 2000.0);
    cfg.source.inner_diameter *= scale;
    cfg.source.depth *= scale;
    cfg.receiver.inner_diameter *= scale * 1.2;
    cfg.receiver.depth *= scale;
    cfg.pivot.z() = 0.17 * scale;
    cfg.receiver_position.x() = 0.045 * scale;
    cfg.grasp_height *= scale;
  }
  auto scene = pour::PourScene::create(cfg, *water);
  if (!scene) {
    state.SkipWithError(scene.error().message.c_str());
    return;
  }
  auto& s = **scene;
  s.advance(0.04, s.pivot(), 0.0);  // settle a little
  const double rate = 40.0 * std::numbers::pi / 180.0;
  std::int64_t substeps = 0;
  const double cpu0 = process_cpu_s();
  for (auto _ : state) {
    const double tilt = std::min(1.9, s.tilt() + rate * 0.01);
    s.advance(0.01, s.pivot(), tilt);  // 5 substeps
    substeps += 5;
  }
  const double cpu = process_cpu_s() - cpu0;
  const double psteps = static_cast<double>(substeps) * particles;
  state.counters["cpu_ns_per_pstep"] = psteps > 0.0 ? 1e9 * cpu / psteps : 0.0;
  state.counters["x_splishsplash"] =
      benchmark::Counter(psteps / kSplishSplashPsteps, benchmark::Counter::kIsRate);
  state.counters["psteps_per_s"] =
      benchmark::Counter(static_cast<double>(substeps) * particles, benchmark::Counter::kIsRate);
  state.counters["rt_factor"] = benchmark::Counter(
      static_cast<double>(substeps) * cfg.solver.substep_s, benchmark::Counter::kIsRate);
  state.counters["particles"] = particles;
}

BENCHMARK(BM_PbfPour)
    ->ArgsProduct({{2000, 5000, 20000}, {1, 2}})
    ->ArgNames({"particles", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  // On a shared machine spinning OpenMP workers stall every barrier when a core is taken by
  // another process; sleeping workers do not. libgomp reads OMP_WAIT_POLICY when it is loaded,
  // so set it and re-execute once; an explicit OMP_WAIT_POLICY (e.g. active) wins.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);  // only returns on failure: then run as we are
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
