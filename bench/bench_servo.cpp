// Servo-step execution time: one ServoLoop::step with the sim HAL (plant integration, encoder
// noise, wrist F/T sensor + gravity compensation + Butterworth) and with the mock HAL, on a
// virtual clock advancing 1 ms per step, the arm streaming a setpoint. Medians and percentiles:
// --benchmark_repetitions=10 --benchmark_report_aggregates_only=true.
#include <benchmark/benchmark.h>

#include <cmath>

#include "hal/mock/mock_arm.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"

namespace {

using namespace sai;

const robot::RobotModel& jaco2() {
  static const robot::RobotModel m = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  return m;
}

void run_loop(benchmark::State& state, rt::ServoLoop& loop, std::int64_t& now) {
  loop.post_event(rt::EventType::kEnable);
  rt::Setpoint sp;
  std::uint64_t i = 0;
  for (auto _ : state) {
    now += 1'000'000;
    if (i % 10 == 0) {
      sp.stamp_ns = now;
      sp.seq = i;
      for (int j = 0; j < 7; ++j)
        sp.velocity[static_cast<std::size_t>(j)] =
            0.2 * std::sin(1e-3 * static_cast<double>(i) + j);
      loop.submit_setpoint(sp);
    }
    loop.step(now);
    ++i;
  }
  benchmark::DoNotOptimize(loop.last_snapshot());
}

void BM_ServoStepSimHal(benchmark::State& state) {
  const auto& m = jaco2();
  std::int64_t now = 1'000'000'000;
  sim::SimArm arm(m.arms[0], {}, [&] { return now; });
  sim::SimFtSensor ft(arm, m.arms[0], *m.ft_sensor, {}, [&] { return now; });
  rt::FtCalibration cal;
  cal.mass_kg = 1.435;
  auto pipeline = rt::FtPipeline::create(*m.ft_sensor, cal, 2, 100.0, 1.0);
  rt::ServoLoop loop(m.arms[0], rt::ServoOptions{}, arm, &ft, std::move(*pipeline));
  run_loop(state, loop, now);
}
BENCHMARK(BM_ServoStepSimHal);

void BM_ServoStepMockHal(benchmark::State& state) {
  const auto& m = jaco2();
  std::int64_t now = 1'000'000'000;
  hal::MockArm arm(7, 0, [&] { return now; });
  rt::ServoLoop loop(m.arms[0], rt::ServoOptions{}, arm);
  run_loop(state, loop, now);
}
BENCHMARK(BM_ServoStepMockHal);

}  // namespace

BENCHMARK_MAIN();
