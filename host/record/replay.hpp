// Replayer: `saictl replay FILE.mcap` (issue 19 §1). Loads the telemetry channels of a sai
// recording (channels with metadata sai.kind = telemetry: /sai/robot_state, /sai/timing, ...)
// on its own thread, then hands the gateway thread the frames whose time has come (due()), at the
// recorded log-time spacing divided by `speed`; the gateway publishes them on its telemetry PUB,
// so observers see them as live. Loading never blocks the caller.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "proto/codec.hpp"
#include "shared/error.hpp"

namespace sai::host::record {

// The telemetry frames of a recording, with their log times (ns), in file order.
struct ReplayFrame {
  std::uint64_t log_ns = 0;
  v1::Frame frame;
};
Result<std::vector<ReplayFrame>> load_telemetry(const std::filesystem::path& path);

class Replayer {
 public:
  Replayer() = default;
  ~Replayer();
  Replayer(const Replayer&) = delete;
  Replayer& operator=(const Replayer&) = delete;

  // Starts loading `path` (it must exist); speed in (0, 100]. Ends a replay already running.
  Result<void> start(const std::filesystem::path& path, double speed);
  void stop();
  // Gateway thread: appends the frames due at now_ns (header not stamped).
  void due(std::int64_t now_ns, std::vector<v1::Frame>& out);
  // Loading or playing.
  bool active() const { return active_.load(std::memory_order_acquire); }
  std::uint64_t sent() const { return sent_; }
  std::string last_error() const;

 private:
  void join();
  std::thread loader_;
  std::atomic<bool> active_{false};
  std::atomic<bool> loaded_{false};
  std::atomic<bool> cancel_{false};
  mutable std::mutex mu_;
  std::vector<ReplayFrame> frames_;
  std::string error_;
  double speed_ = 1.0;
  std::size_t next_ = 0;
  std::int64_t t0_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace sai::host::record
