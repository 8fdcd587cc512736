// netmon: per-operator network deadline detector (dissertation §5.2: "no packet within
// lambda_deadline ms" = disconnection, regardless of the link type; DESIGN.md §1, §5).
//
// Promises:
//  * on_sample(t) records an operator sample's arrival (CLOCK_MONOTONIC ns) and returns
//  kReconnected
//    if the operator was in dropout; poll(now) returns kDropout once, when now - last arrival
//    exceeds the deadline. Before the first sample nothing fires.
//  * Inter-arrival statistics (count, mean, stddev by Welford, min, max) and counters of dropouts.
//  * No allocation, no locks, no I/O: the caller owns threading. ZeroMQ-free.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <string>

namespace sai::host::netmon {

enum class LinkEvent { kNone, kDropout, kReconnected };

struct InterArrivalStats {
  std::int64_t count = 0;  // inter-arrival intervals seen
  double mean_ms = 0.0;
  double stddev_ms = 0.0;
  double min_ms = 0.0;
  double max_ms = 0.0;
  std::int64_t dropouts = 0;
  std::int64_t out_of_order = 0;  // samples stamped before the previous one (ignored)
};

class DeadlineDetector {
 public:
  static constexpr std::int64_t kDefaultDeadlineNs = 50'000'000;  // lambda_deadline = 50 ms

  explicit DeadlineDetector(std::int64_t deadline_ns = kDefaultDeadlineNs);

  LinkEvent on_sample(std::int64_t t_ns);
  LinkEvent poll(std::int64_t now_ns);

  bool connected() const { return have_sample_ && !in_dropout_; }
  bool in_dropout() const { return in_dropout_; }
  std::int64_t deadline_ns() const { return deadline_ns_; }
  std::int64_t last_sample_ns() const { return last_ns_; }
  // Time the dropout was detected (deadline fired), valid while in_dropout().
  std::int64_t dropout_since_ns() const { return dropout_ns_; }
  InterArrivalStats stats() const;
  void reset();

 private:
  std::int64_t deadline_ns_;
  bool have_sample_ = false;
  bool in_dropout_ = false;
  std::int64_t last_ns_ = 0;
  std::int64_t dropout_ns_ = 0;
  std::int64_t count_ = 0;
  double mean_ = 0.0, m2_ = 0.0;  // ns, Welford
  double min_ = std::numeric_limits<double>::infinity(), max_ = 0.0;
  std::int64_t dropouts_ = 0, out_of_order_ = 0;
};

// One detector per operator id (allocates only when a new operator appears).
class NetworkMonitor {
 public:
  explicit NetworkMonitor(std::int64_t deadline_ns = DeadlineDetector::kDefaultDeadlineNs)
      : deadline_ns_(deadline_ns) {}
  LinkEvent on_sample(const std::string& operator_id, std::int64_t t_ns);
  // Polls every operator; calls on_event(operator_id, event) for each that changed.
  template <class F>
  void poll(std::int64_t now_ns, F&& on_event) {
    for (auto& [id, det] : detectors_) {
      const LinkEvent ev = det.poll(now_ns);
      if (ev != LinkEvent::kNone) on_event(id, ev);
    }
  }
  const DeadlineDetector* find(const std::string& operator_id) const;
  void remove(const std::string& operator_id) { detectors_.erase(operator_id); }

 private:
  std::int64_t deadline_ns_;
  std::map<std::string, DeadlineDetector> detectors_;
};

}  // namespace sai::host::netmon
