#include "host/netmon/deadline_detector.hpp"

#include <algorithm>
#include <cmath>

namespace sai::host::netmon {

DeadlineDetector::DeadlineDetector(std::int64_t deadline_ns)
    : deadline_ns_(deadline_ns > 0 ? deadline_ns : kDefaultDeadlineNs) {}

LinkEvent DeadlineDetector::on_sample(std::int64_t t_ns) {
  if (have_sample_ && t_ns < last_ns_) {
    ++out_of_order_;
    return LinkEvent::kNone;
  }
  if (have_sample_) {
    const double dt = static_cast<double>(t_ns - last_ns_);
    ++count_;
    const double delta = dt - mean_;
    mean_ += delta / static_cast<double>(count_);
    m2_ += delta * (dt - mean_);
    min_ = std::min(min_, dt);
    max_ = std::max(max_, dt);
  }
  have_sample_ = true;
  last_ns_ = t_ns;
  if (in_dropout_) {
    in_dropout_ = false;
    return LinkEvent::kReconnected;
  }
  return LinkEvent::kNone;
}

LinkEvent DeadlineDetector::poll(std::int64_t now_ns) {
  if (!have_sample_ || in_dropout_) return LinkEvent::kNone;
  if (now_ns - last_ns_ > deadline_ns_) {
    in_dropout_ = true;
    dropout_ns_ = now_ns;
    ++dropouts_;
    return LinkEvent::kDropout;
  }
  return LinkEvent::kNone;
}

InterArrivalStats DeadlineDetector::stats() const {
  InterArrivalStats s;
  s.count = count_;
  s.mean_ms = mean_ * 1e-6;
  s.stddev_ms = count_ > 1 ? std::sqrt(m2_ / static_cast<double>(count_ - 1)) * 1e-6 : 0.0;
  s.min_ms = count_ > 0 ? min_ * 1e-6 : 0.0;
  s.max_ms = max_ * 1e-6;
  s.dropouts = dropouts_;
  s.out_of_order = out_of_order_;
  return s;
}

void DeadlineDetector::reset() { *this = DeadlineDetector(deadline_ns_); }

LinkEvent NetworkMonitor::on_sample(const std::string& operator_id, std::int64_t t_ns) {
  auto it = detectors_.find(operator_id);
  if (it == detectors_.end())
    it = detectors_.emplace(operator_id, DeadlineDetector(deadline_ns_)).first;
  return it->second.on_sample(t_ns);
}

const DeadlineDetector* NetworkMonitor::find(const std::string& operator_id) const {
  auto it = detectors_.find(operator_id);
  return it == detectors_.end() ? nullptr : &it->second;
}

}  // namespace sai::host::netmon
