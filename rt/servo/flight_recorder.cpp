#include "rt/servo/flight_recorder.hpp"

#include <cerrno>
#include <cstring>
#include <sstream>

#include "shared/io/atomic_file.hpp"

namespace sai::rt {

FlightRecorder::FlightRecorder(std::size_t capacity) : ring_(capacity == 0 ? 1 : capacity) {}

void FlightRecorder::append(const FlightRecord& r) noexcept {
  if (frozen_.load(std::memory_order_acquire)) return;
  ring_[next_] = r;
  next_ = (next_ + 1) % ring_.size();
  if (count_ < ring_.size()) ++count_;
}

std::vector<FlightRecord> FlightRecorder::snapshot() const {
  std::vector<FlightRecord> out;
  out.reserve(count_);
  const std::size_t start = (next_ + ring_.size() - count_) % ring_.size();
  for (std::size_t i = 0; i < count_; ++i) out.push_back(ring_[(start + i) % ring_.size()]);
  return out;
}

Result<void> FlightRecorder::dump_csv(const std::filesystem::path& file, int dof) const {
  std::ostringstream os;
  os << "cycle,stamp_ns,state,reason";
  for (const char* p : {"q", "dq", "cmd"}) {
    for (int j = 0; j < dof; ++j) os << ',' << p << j;
  }
  os << '\n';
  os.precision(9);
  for (const auto& r : snapshot()) {
    os << r.cycle << ',' << r.stamp_ns << ',' << to_string(r.state) << ',' << to_string(r.reason);
    for (const auto* arr : {&r.q, &r.dq, &r.command}) {
      for (int j = 0; j < dof; ++j) os << ',' << (*arr)[static_cast<std::size_t>(j)];
    }
    os << '\n';
  }
  auto w = io::write_file_atomic(file, os.str());
  if (!w) {
    return make_error(w.error().code, "flight recorder: " + w.error().message +
                                          "; pass a writable --flight-dump path");
  }
  return {};
}

}  // namespace sai::rt
