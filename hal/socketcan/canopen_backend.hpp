// The `canopen` HAL backend's factory (registered in hal/registry.cpp): loads the --hal-config
// YAML, opens the transport (a SocketCAN interface, or for `interface: emulator` a socket pair
// with emulated drives on a thread at its far end, started at the arm's home pose), and brings
// the drives up (CanopenArm::bring_up). Notes report the bus load the config implies.
#pragma once

#include "hal/registry.hpp"

namespace sai::hal::socketcan {

Result<ArmBackend> make_canopen_arm(const ArmBackendConfig& config);

}  // namespace sai::hal::socketcan
