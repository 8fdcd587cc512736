#include "rt/servo/safety.hpp"

namespace sai::rt {

const char* to_string(SafetyState s) {
  switch (s) {
    case SafetyState::kDisabled:
      return "disabled";
    case SafetyState::kReady:
      return "ready";
    case SafetyState::kEnabled:
      return "enabled";
    case SafetyState::kHold:
      return "hold";
    case SafetyState::kFault:
      return "fault";
  }
  return "unknown";
}

const char* to_string(Reason r) {
  switch (r) {
    case Reason::kNone:
      return "none";
    case Reason::kStaleCommand:
      return "stale-command";
    case Reason::kEstop:
      return "e-stop";
    case Reason::kUserHold:
      return "user-hold";
    case Reason::kHalReadError:
      return "hal-read-error";
    case Reason::kHalStale:
      return "hal-stale";
    case Reason::kHalFault:
      return "hal-fault";
    case Reason::kNonFiniteInput:
      return "non-finite-input";
    case Reason::kPositionOutOfRange:
      return "position-out-of-range";
    case Reason::kNonFiniteCommand:
      return "non-finite-command";
    case Reason::kWriteFailed:
      return "write-failed";
    case Reason::kShutdown:
      return "shutdown";
    case Reason::kPlannerFailure:
      return "planner-failure";
    case Reason::kEncoderFrozen:
      return "encoder-frozen";
  }
  return "unknown";
}

}  // namespace sai::rt
