// Flight recorder: a preallocated ring of the last N servo states. The servo thread appends one
// record per cycle (no allocation, no I/O) and freezes the ring when it enters Fault; a non-RT
// thread then dumps it (CSV) and releases it. Appends while frozen are dropped, so the dump
// shows exactly the cycles before the fault. Every fault freezes it again after a reset has
// released it (freezes() counts them), and each dump gets its own timestamped name
// (flight_dump_path), so the next fault or the next run never overwrites an earlier dump.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "hal/types.hpp"
#include "rt/servo/safety.hpp"
#include "shared/error.hpp"

namespace sai::rt {

struct FlightRecord {
  std::uint64_t cycle = 0;
  std::int64_t stamp_ns = 0;
  SafetyState state = SafetyState::kDisabled;
  Reason reason = Reason::kNone;
  hal::JointArray q{};
  hal::JointArray dq{};
  hal::JointArray command{};
  std::uint32_t hal_fault_code =
      0;  // the device's fault code (e.g. canopen: kind, node, EMCY code)
};

class FlightRecorder {
 public:
  explicit FlightRecorder(std::size_t capacity = 2000);

  // Servo thread.
  void append(const FlightRecord& r) noexcept;
  void freeze() noexcept {
    if (!frozen_.exchange(true, std::memory_order_acq_rel)) {
      freezes_.fetch_add(1, std::memory_order_release);
    }
  }
  // Faults recorded so far (one freeze each).
  std::uint64_t freezes() const noexcept { return freezes_.load(std::memory_order_acquire); }

  // Non-RT side: true once frozen (a dump is due).
  bool frozen() const noexcept { return frozen_.load(std::memory_order_acquire); }
  // Records oldest first; only meaningful while frozen.
  std::vector<FlightRecord> snapshot() const;
  Result<void> dump_csv(const std::filesystem::path& file, int dof) const;
  void release() noexcept { frozen_.store(false, std::memory_order_release); }
  std::size_t capacity() const { return ring_.size(); }

 private:
  std::vector<FlightRecord> ring_;
  std::size_t next_ = 0;
  std::size_t count_ = 0;
  std::atomic<bool> frozen_{false};
  std::atomic<std::uint64_t> freezes_{0};
};

// "<prefix>-<arm>-<UTC YYYYmmddTHHMMSS>-<pid>-<n>.csv": the n-th fault of this run, never the
// name of an earlier dump of this or another run.
std::filesystem::path flight_dump_path(const std::string& prefix, const std::string& arm,
                                       std::uint64_t n);

}  // namespace sai::rt
