// hal::Arm and hal::FtSensor: all the servo loop knows of a robot. Implementations: mock/
// (scriptable, fault injection, for tests), sim (the digital twin in sim/arm), socketcan/.
// Promise for implementations: read() and write() are RT-safe (no allocation, no locks shared
// with other threads that could block unboundedly) and return within their documented bound.
#pragma once

#include "hal/types.hpp"

namespace sai::hal {

class Arm {
 public:
  virtual ~Arm() = default;
  virtual int dof() const = 0;
  // Latest joint state. kStale when the device produced no new sample since the last read.
  virtual HalStatus read(ArmState& out) noexcept = 0;
  // Joint-velocity command; refused with kDisabled unless enabled.
  virtual HalStatus write(const JointVelocityCommand& cmd) noexcept = 0;
  virtual HalStatus enable() noexcept = 0;
  virtual HalStatus disable() noexcept = 0;
};

class FtSensor {
 public:
  virtual ~FtSensor() = default;
  // Latest wrench sample (sensor frame). kStale when no new sample since the last read.
  virtual HalStatus read(WrenchSample& out) noexcept = 0;
};

}  // namespace sai::hal
