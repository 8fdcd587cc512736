// Servo cycle with the canopen HAL (Jaco2: 7 CiA 402 drives, emulated in-process on a thread at
// the far end of a socket pair) vs the sim HAL, both paced at 1 kHz on the real clock like the
// servo thread; and the CANopen master alone (read + write: drain the socket, decode 14 TPDOs,
// send 7 RPDOs + SYNC). Manual time = the wall time of step() (or read + write); counters:
// p50_us / p99_us of that time within the run, cpu_us = thread CPU time per cycle,
// tx_frames / rx_frames per cycle, fifo = 1 when the thread got SCHED_FIFO 90. Figures in
// docs/canopen.md come from
//   bench_canopen --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "hal/registry.hpp"
#include "hal/socketcan/canopen_arm.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"
#include "shared/stats/percentile.hpp"

namespace {

using namespace sai;

constexpr int kIterations = 3000;

const robot::RobotModel& jaco2() {
  static const robot::RobotModel m = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  return m;
}

std::int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return realtime::to_ns(ts);
}

// The servo thread runs at SCHED_FIFO 90 (sai-rt); so does the measuring thread when allowed, so
// that the emulator thread (FIFO 85) does not preempt what is measured. Counter fifo = 1 if so.
double servo_priority() {
  sched_param sp{};
  sp.sched_priority = 90;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0 ? 1.0 : 0.0;
}

struct Pacer {
  std::int64_t next = realtime::monotonic_ns();
  void wait() {
    next += 1'000'000;
    const std::int64_t now = realtime::monotonic_ns();
    if (next < now) next = now;
    realtime::sleep_until_ns(next);
  }
};

void report(benchmark::State& state, std::vector<double>& us, double cpu_ns_total) {
  std::sort(us.begin(), us.end());
  if (us.empty()) return;
  state.counters["p50_us"] = stats::percentile(us, 50.0);
  state.counters["p99_us"] = stats::percentile(us, 99.0);
  state.counters["cpu_us"] = cpu_ns_total * 1e-3 / static_cast<double>(us.size());
}

hal::ArmBackend make(const char* kind) {
  hal::ArmBackendConfig c;
  c.robot = &jaco2();
  c.arm_index = 0;
  if (std::string(kind) == "canopen") c.hal_config = SAI_CONFIG_DIR "/hal/jaco2-emulated.yaml";
  auto b = hal::make_arm(kind, c);
  if (!b) {
    std::fprintf(stderr, "bench_canopen: %s\n", b.error().message.c_str());
    std::exit(1);
  }
  return std::move(*b);
}

void servo_bench(benchmark::State& state, const char* kind) {
  const double fifo = servo_priority();
  auto backend = make(kind);
  rt::ServoOptions opts = rt::ServoOptions::from_config(jaco2().servo);
  opts.hal_stale_ms = 1000;
  rt::ServoLoop loop(jaco2().arms[0], opts, *backend.arm);  // F/T not in either run
  loop.post_event(rt::EventType::kEnable);
  Pacer pace;
  for (int i = 0; i < 300; ++i) {  // drives to Operation Enabled
    pace.wait();
    loop.step(realtime::monotonic_ns());
  }
  std::vector<double> us;
  us.reserve(kIterations);
  double cpu = 0.0;
  rt::Setpoint sp;
  std::uint64_t i = 0;
  for (auto _ : state) {
    pace.wait();
    const std::int64_t now = realtime::monotonic_ns();
    if (i % 10 == 0) {
      sp.stamp_ns = now;
      sp.seq = i + 1;
      for (int j = 0; j < 7; ++j)
        sp.velocity[static_cast<std::size_t>(j)] =
            0.1 * std::sin(1e-3 * static_cast<double>(i) + j);
      loop.submit_setpoint(sp);
    }
    const std::int64_t c0 = thread_cpu_ns();
    const std::int64_t t0 = realtime::monotonic_ns();
    loop.step(t0);
    const std::int64_t t1 = realtime::monotonic_ns();
    cpu += static_cast<double>(thread_cpu_ns() - c0);
    state.SetIterationTime(static_cast<double>(t1 - t0) * 1e-9);
    us.push_back(static_cast<double>(t1 - t0) * 1e-3);
    ++i;
  }
  report(state, us, cpu);
  state.counters["fifo"] = fifo;
  if (loop.state() != rt::SafetyState::kEnabled) state.SkipWithError(rt::to_string(loop.reason()));
}

void BM_ServoCycleCanopenHal(benchmark::State& state) { servo_bench(state, "canopen"); }
BENCHMARK(BM_ServoCycleCanopenHal)
    ->UseManualTime()
    ->Iterations(kIterations)
    ->Unit(benchmark::kMicrosecond);

void BM_ServoCycleSimHal(benchmark::State& state) { servo_bench(state, "sim"); }
BENCHMARK(BM_ServoCycleSimHal)
    ->UseManualTime()
    ->Iterations(kIterations)
    ->Unit(benchmark::kMicrosecond);

// The master alone: what the canopen HAL costs the servo thread per cycle.
void BM_CanopenMasterCycle(benchmark::State& state) {
  const double fifo = servo_priority();
  auto backend = make("canopen");
  auto* arm = dynamic_cast<hal::socketcan::CanopenArm*>(backend.arm.get());
  hal::ArmState s;
  hal::JointVelocityCommand cmd;
  cmd.dof = 7;
  arm->enable();
  Pacer pace;
  for (int i = 0; i < 300; ++i) {
    pace.wait();
    arm->read(s);
    arm->write(cmd);
  }
  const auto tx0 = arm->transport().counters().tx_frames.load();
  const auto rx0 = arm->transport().counters().rx_frames.load();
  std::vector<double> us;
  us.reserve(kIterations);
  double cpu = 0.0;
  std::uint64_t i = 0;
  for (auto _ : state) {
    pace.wait();
    for (int j = 0; j < 7; ++j)
      cmd.velocity[static_cast<std::size_t>(j)] =
          0.05 * std::sin(1e-3 * static_cast<double>(i) + j);
    const std::int64_t c0 = thread_cpu_ns();
    const std::int64_t t0 = realtime::monotonic_ns();
    arm->read(s);
    arm->write(cmd);
    const std::int64_t t1 = realtime::monotonic_ns();
    cpu += static_cast<double>(thread_cpu_ns() - c0);
    state.SetIterationTime(static_cast<double>(t1 - t0) * 1e-9);
    us.push_back(static_cast<double>(t1 - t0) * 1e-3);
    ++i;
  }
  report(state, us, cpu);
  const double n = static_cast<double>(us.size());
  state.counters["tx_frames"] =
      static_cast<double>(arm->transport().counters().tx_frames.load() - tx0) / n;
  state.counters["rx_frames"] =
      static_cast<double>(arm->transport().counters().rx_frames.load() - rx0) / n;
  state.counters["tpdo_missed"] = static_cast<double>(arm->stats().tpdo_missed);
  state.counters["fifo"] = fifo;
  if (s.fault_code != 0) state.SkipWithError(arm->describe_fault(s.fault_code).c_str());
}
BENCHMARK(BM_CanopenMasterCycle)
    ->UseManualTime()
    ->Iterations(kIterations)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
