// HAL backend registry (DESIGN.md §3): sai-rt picks an arm backend by name (`mock`, `sim`,
// `canopen`, ...) and never includes a backend's headers, as ros2_control picks mock hardware by
// configuration. Backends inside sai_hal (mock, canopen) are built in; others register themselves
// from the library that implements them (the sim backend from sai_sim_backend, which sai-rt
// links) with a static ArmBackendRegistrar. Creation happens at start-up only (non-RT).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hal/arm.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::hal {

// What a backend gets to build the hardware of one arm.
struct ArmBackendConfig {
  const robot::RobotModel* robot = nullptr;  // required
  int arm_index = 0;                         // which of robot->arms
  std::string hal_config;                    // backend config file (--hal-config), may be empty
  double rate_hz = 1000.0;                   // servo rate
  std::uint64_t seed = 1;                    // seed of simulated noise
  // Backend-specific options by name (the sim backend's "liquid", "container", "fill-g",
  // "config-dir"); a backend rejects names or values it does not know.
  std::map<std::string, std::string> options;
};

// The simulated liquid's ground truth (sim backend with --liquid), grams, and how far its
// simulation has run (simulated seconds since it started: it may fall behind the wall clock).
struct SimLiquidTruth {
  double receiver_g = 0.0;
  double spilled_g = 0.0;
  double sim_time_s = 0.0;
};

// The hardware of one arm: the arm, and the wrist F/T sensor when the backend provides one.
struct ArmBackend {
  std::unique_ptr<Arm> arm;
  std::unique_ptr<FtSensor> ft;
  std::vector<std::string> notes;  // start-up information for the operator (bus load, ...)
  // The device's own sample watchdog window (canopen: tpdo_miss_limit cycles), ms: samples may
  // legitimately be missing this long, so the servo loop's HAL-stale watchdog should not be
  // shorter. 0 = no such watchdog (sim, mock).
  double stale_window_ms = 0.0;
  // A simulated part that runs in its own thread (the sim backend's liquid, --liquid): its
  // simulated seconds per wall second. Empty for backends without one. Any thread, lock-free.
  std::function<double()> liquid_realtime_factor;
  // Its ground truth (simulation only): grams in the receiving container and grams spilled
  // (ArmState.twin_poured_g / twin_spilled_g). Empty for backends without one. Any thread.
  std::function<SimLiquidTruth()> liquid_truth;
};

using ArmFactory = std::function<Result<ArmBackend>(const ArmBackendConfig&)>;

// Registers `name` (replacing an earlier one of that name). Returns true, for static registrars.
bool register_arm_backend(const std::string& name, const std::string& summary, ArmFactory factory);
// Builds the named backend's hardware; an error names the unknown backend and the known ones.
Result<ArmBackend> make_arm(std::string_view kind, const ArmBackendConfig& config);
// Registered names, sorted.
std::vector<std::string> arm_backend_names();
bool has_arm_backend(std::string_view kind);

struct ArmBackendRegistrar {
  ArmBackendRegistrar(const std::string& name, const std::string& summary, ArmFactory factory) {
    register_arm_backend(name, summary, std::move(factory));
  }
};

}  // namespace sai::hal
