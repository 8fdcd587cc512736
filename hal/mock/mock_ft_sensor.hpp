// MockFtSensor: a hal::FtSensor for unit tests; returns a settable wrench (new stamp every read)
// or injected stale / NaN samples. Never allocates.
#pragma once

#include <atomic>
#include <functional>

#include "hal/arm.hpp"

namespace sai::hal {

class MockFtSensor : public FtSensor {
 public:
  using Clock = std::function<std::int64_t()>;
  explicit MockFtSensor(Clock clock = {});

  HalStatus read(WrenchSample& out) noexcept override;

  void set_wrench(const std::array<double, 3>& force, const std::array<double, 3>& torque);
  void set_stale(bool stale) { stale_.store(stale); }
  void set_nan(bool nan) { nan_.store(nan); }

 private:
  Clock clock_;
  WrenchSample sample_{};
  std::atomic<bool> stale_{false};
  std::atomic<bool> nan_{false};
};

}  // namespace sai::hal
