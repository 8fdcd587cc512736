#include "hal/socketcan/canopen_backend.hpp"

#include <cstdio>

#include "hal/socketcan/canopen_arm.hpp"
#include "hal/socketcan/canopen_config.hpp"
#include "hal/socketcan/emulator/drive_emulator.hpp"

namespace sai::hal::socketcan {

Result<ArmBackend> make_canopen_arm(const ArmBackendConfig& c) {
  if (c.hal_config.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "the canopen HAL needs its bus configuration: --hal-config FILE (e.g. "
                      "config/hal/jaco2-emulated.yaml; format in docs/canopen.md)");
  }
  auto cfg = load_canopen_config(c.hal_config);
  if (!cfg) return std::unexpected(cfg.error());
  auto arm_cfg = arm_config_for(*cfg, *c.robot, c.arm_index);
  if (!arm_cfg) return std::unexpected(arm_cfg.error());
  const auto& model = c.robot->arms[static_cast<std::size_t>(c.arm_index)];
  const CanopenArmConfig& ac = **arm_cfg;

  std::unique_ptr<CanTransport> transport;
  std::unique_ptr<DriveEmulator> emulator;
  if (ac.interface == "emulator") {
    auto pair = SocketPairTransport::create_pair("emulator:" + model.name);
    if (!pair) return std::unexpected(pair.error());
    std::vector<EmulatedDriveParams> drives;
    for (std::size_t j = 0; j < ac.joints.size(); ++j) {
      EmulatedDriveParams p;
      p.node = ac.joints[j].node;
      p.motor_tau_s = cfg->emulator.motor_tau_s;
      p.initial_position = j < model.home.size() ? ac.joints[j].units.to_counts(model.home[j]) : 0;
      drives.push_back(p);
    }
    emulator = std::make_unique<DriveEmulator>(std::move(pair->second), std::move(drives));
    emulator->start();
    transport = std::move(pair->first);
  } else {
    auto t = SocketCanTransport::open(ac.interface);
    if (!t) {
      return make_error(t.error().code, cfg->file + ": canopen.interface: " + t.error().message);
    }
    transport = std::move(*t);
  }
  auto arm = std::make_unique<CanopenArm>(std::move(transport), *cfg, ac, model);
  if (emulator) arm->attach_emulator(std::move(emulator));
  if (auto r = arm->bring_up(); !r) {
    return make_error(r.error().code, cfg->file + ": " + r.error().message);
  }
  ArmBackend b;
  const BusLoad load = bus_load(static_cast<int>(ac.joints.size()), c.rate_hz, cfg->bitrate);
  char buf[320];
  std::snprintf(
      buf, sizeof(buf),
      "canopen: arm '%s': %zu drives on '%s' %s: %d frames per cycle, %d bits (worst-case "
      "stuffing) = %.0f%% of %.0f kbit/s at %.0f Hz; at most %.0f Hz fit",
      model.name.c_str(), ac.joints.size(), ac.interface.c_str(),
      ac.interface == "emulator" ? "(in-process emulated drives; no bus bandwidth limit)" : "",
      load.frames_per_cycle, load.bits_per_cycle, 100.0 * load.load, cfg->bitrate / 1000.0,
      c.rate_hz, load.max_rate_hz);
  b.notes.push_back(buf);
  if (ac.interface != "emulator" && load.load > 0.8) {
    b.notes.push_back(
        "warning: the bus is overloaded at this servo rate; lower --rate to at most " +
        std::to_string(static_cast<int>(0.8 * load.max_rate_hz)) +
        " Hz or split the drives over more buses");
  }
  b.stale_window_ms = 1000.0 * cfg->tpdo_miss_limit / c.rate_hz;
  b.arm = std::move(arm);
  return b;
}

}  // namespace sai::hal::socketcan
