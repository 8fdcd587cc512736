// The servo loop's safety state machine (DESIGN.md §3, CiA 402-like) and the reason codes it
// publishes to the host.
//
//   Disabled --enable--> Ready --setpoint newer than the enable/reset--> Enabled
//   Enabled --stale setpoint / hold / e-stop--> Hold   (decelerate to zero within limits)
//   Hold(stale) --fresh setpoint--> Enabled;  Hold(e-stop, user) --reset--> Ready
//   any --HAL fault / NaN input / position out of range / bad command--> Fault
//   Fault --reset (once stopped and the HAL reads cleanly)--> Ready
// The e-stop is latched: setpoints are ignored until an explicit reset.
#pragma once

#include <cstdint>

namespace sai::rt {

enum class SafetyState : std::uint8_t { kDisabled = 0, kReady, kEnabled, kHold, kFault };

enum class Reason : std::uint16_t {
  kNone = 0,
  kStaleCommand,        // no fresh setpoint within the staleness timeout
  kEstop,               // software e-stop (latched)
  kUserHold,            // hold requested
  kHalReadError,        // consecutive failed HAL reads
  kHalStale,            // HAL samples stopped advancing (frozen or stale)
  kHalFault,            // device reports a fault
  kNonFiniteInput,      // NaN/Inf in the HAL state
  kPositionOutOfRange,  // measured position beyond a joint limit
  kNonFiniteCommand,    // a computed command was not finite (never written)
  kWriteFailed,         // consecutive failed HAL writes
  kShutdown,            // process stopping
  kPlannerFailure,
  kEncoderFrozen,  // the reading did not change while the arm was commanded to move
};

const char* to_string(SafetyState s);
const char* to_string(Reason r);

}  // namespace sai::rt
