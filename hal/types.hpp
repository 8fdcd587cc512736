// Fixed-size data exchanged with the hardware abstraction layer. Trivially copyable, so they
// can travel through the RT primitives (SpscQueue, TripleBuffer) without allocation.
#pragma once

#include <array>
#include <cstdint>

#include "shared/kinematics/chain.hpp"

namespace sai::hal {

inline constexpr int kMaxJoints = kinematics::kMaxDof;
using JointArray = std::array<double, kMaxJoints>;

// Result of a HAL call. No exceptions and no strings on the RT path.
enum class HalStatus : std::uint8_t {
  kOk = 0,
  kStale,     // no new sample since the last read (stamp unchanged)
  kTimeout,   // device did not answer in time
  kFault,     // device reports a fault (see fault_code)
  kDisabled,  // write refused: arm not enabled
  kIoError,
};

const char* to_string(HalStatus s);

enum class DeviceState : std::uint8_t { kDisabled = 0, kEnabled, kFault };

struct ArmState {
  int dof = 0;
  JointArray position{};  // rad (m for prismatic joints)
  JointArray velocity{};  // rad/s
  JointArray effort{};    // Nm (N)
  DeviceState state = DeviceState::kDisabled;
  std::uint32_t fault_code = 0;  // device-specific, 0 = none
  std::int64_t stamp_ns = 0;     // CLOCK_MONOTONIC time of the sample
};

struct JointVelocityCommand {
  int dof = 0;
  JointArray velocity{};      // rad/s
  std::int64_t stamp_ns = 0;  // when the command was computed
  std::uint64_t seq = 0;      // servo cycle counter
};

struct WrenchSample {
  std::array<double, 3> force{};   // N, sensor frame
  std::array<double, 3> torque{};  // Nm, sensor frame
  std::int64_t stamp_ns = 0;
};

}  // namespace sai::hal
