// hal::Arm and hal::FtSensor: all the servo loop knows of a robot. Implementations: mock/
// (scriptable, fault injection, for tests), sim (the digital twin in sim/arm), socketcan/
// (CiA 402 drives over CANopen). They are created by name through hal/registry.hpp; fault/'s
// FaultInjectingArm can wrap any of them (sai-rt --inject).
// Promise for implementations: read() and write() are RT-safe (no allocation, no locks shared
// with other threads that could block unboundedly) and return within their documented bound.
#pragma once

#include <cstdint>
#include <string>

#include "hal/types.hpp"

namespace sai::hal {

// What the servo loop's safety state asks of a device that has its own stop function (a CiA 402
// drive's quick stop). kNone: normal operation.
enum class StopRequest : std::uint8_t { kNone = 0, kHold, kEstop };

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
  // The servo loop's stop state changed (called from the servo thread when it changes; RT-safe).
  // Devices without a stop function of their own ignore it: the servo loop decelerates anyway.
  virtual void request_stop(StopRequest /*request*/) noexcept {}
  // Readable text for a fault_code this device reported (non-RT: may allocate).
  virtual std::string describe_fault(std::uint32_t code) const {
    return code == 0 ? "none" : "device fault code " + std::to_string(code);
  }
};

class FtSensor {
 public:
  virtual ~FtSensor() = default;
  // Latest wrench sample (sensor frame). kStale when no new sample since the last read.
  virtual HalStatus read(WrenchSample& out) noexcept = 0;
};

}  // namespace sai::hal
