#include "hal/mock/mock_ft_sensor.hpp"

#include "shared/realtime/clock.hpp"

#include <limits>

namespace sai::hal {

MockFtSensor::MockFtSensor(Clock clock)
    : clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)) {}

void MockFtSensor::set_wrench(const std::array<double, 3>& force,
                              const std::array<double, 3>& torque) {
  sample_.force = force;
  sample_.torque = torque;
}

HalStatus MockFtSensor::read(WrenchSample& out) noexcept {
  if (stale_.load()) {
    out = sample_;
    return HalStatus::kStale;
  }
  sample_.stamp_ns = clock_();
  out = sample_;
  if (nan_.load()) out.force[0] = std::numeric_limits<double>::quiet_NaN();
  return HalStatus::kOk;
}

}  // namespace sai::hal
