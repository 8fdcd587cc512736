// ServoThread: runs the ServoLoops of all arms in one thread at a fixed rate with an
// absolute-deadline sleep (clock_nanosleep TIMER_ABSTIME). On overrun the missed periods are
// skipped and counted, keeping the phase. Wake-up latency (wake - deadline) and execution time
// go into fixed 1 us-bin histograms. A stop request puts every loop into Hold(shutdown); the
// thread exits once all arms have stopped. An arm still moving after `stop_timeout_s` is braked
// at its full acc_max (ServoLoop::force_stop) for up to another timeout (at least 2 s). Every exit disables the
// HAL of every arm.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "rt/runtime/rt_setup.hpp"
#include "rt/servo/servo_loop.hpp"
#include "shared/realtime/latency_histogram.hpp"

namespace sai::rt {

struct ServoThreadOptions {
  double rate_hz = 1000.0;
  RtThreadOptions thread{"sai-servo", 90, -1};
  RtMode mode = RtMode::kBestEffort;
  std::int64_t histogram_max_us = 20000;
  double stop_timeout_s = 5.0;
};

struct ServoTiming {
  realtime::LatencyHistogram::Summary wakeup;
  realtime::LatencyHistogram::Summary exec;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;  // periods skipped
};

class ServoThread {
 public:
  ServoThread(std::vector<ServoLoop*> loops, ServoThreadOptions options);
  ~ServoThread();
  ServoThread(const ServoThread&) = delete;
  ServoThread& operator=(const ServoThread&) = delete;

  // Starts the thread; returns the RT set-up error in enforce mode.
  Result<RtThreadReport> start();
  void request_stop() noexcept;
  void join();
  bool running() const { return running_.load(); }

  // Valid after join() (single-writer histograms).
  ServoTiming timing() const;
  const realtime::LatencyHistogram& wakeup_histogram() const { return wakeup_; }
  const realtime::LatencyHistogram& exec_histogram() const { return exec_; }
  std::uint64_t overruns() const { return overruns_.load(); }
  std::uint64_t cycles() const { return cycles_.load(); }
  std::uint64_t forced_stops() const { return forced_stops_.load(); }
  // First deadline and period, for phase checks.
  std::int64_t start_ns() const { return start_ns_; }
  std::int64_t period_ns() const { return period_ns_; }
  std::int64_t last_deadline_ns() const { return last_deadline_.load(); }

 private:
  void run() noexcept;

  std::vector<ServoLoop*> loops_;
  ServoThreadOptions options_;
  std::int64_t period_ns_;
  std::int64_t start_ns_ = 0;
  realtime::LatencyHistogram wakeup_;
  realtime::LatencyHistogram exec_;
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> forced_stops_{0};
  std::atomic<std::int64_t> last_deadline_{0};
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace sai::rt
