#include "hal/types.hpp"

namespace sai::hal {

const char* to_string(HalStatus s) {
  switch (s) {
    case HalStatus::kOk:
      return "ok";
    case HalStatus::kStale:
      return "stale";
    case HalStatus::kTimeout:
      return "timeout";
    case HalStatus::kFault:
      return "fault";
    case HalStatus::kDisabled:
      return "disabled";
    case HalStatus::kIoError:
      return "io-error";
  }
  return "unknown";
}

}  // namespace sai::hal
