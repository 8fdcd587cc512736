// A canopen HAL on emulated drives for tests: the Jaco2 model (7 joints) or a test arm, a config
// parsed from text (short timeouts), a socket pair with a DriveEmulator thread at its far end,
// and the CanopenArm brought up on it. cycle() is one servo cycle by hand (read, write, 1 ms
// sleep); until() waits on observable state with a generous timeout, never on timing.
#pragma once

#include <time.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "hal/socketcan/canopen_arm.hpp"
#include "hal/socketcan/canopen_config.hpp"
#include "hal/socketcan/emulator/drive_emulator.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::test {

inline std::string canopen_yaml(int joints, const std::string& extra = "") {
  std::string y =
      "canopen:\n"
      "  interface: emulator\n"
      "  heartbeat_ms: 20\n"
      "  heartbeat_timeout_ms: 300\n"
      "  boot_timeout_ms: 3000\n"
      "  sdo_timeout_ms: 500\n"
      "  tpdo_miss_limit: 40\n"
      "  enable_timeout_ms: 1500\n" +
      extra +
      "  arms:\n"
      "    - joints:\n";
  for (int j = 0; j < joints; ++j) {
    y += "        - {node: " + std::to_string(j + 1) +
         ", counts_per_rev: 16384, gear_ratio: " + (j < 4 ? "160" : "121") +
         ", direction: " + (j == 3 ? "-1" : "1") + ", offset: " + (j == 1 ? "0.25" : "0.0") +
         ", rated_torque: 20}\n";
  }
  return y;
}

inline const robot::RobotModel& jaco2_model() {
  static const robot::RobotModel m = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  return m;
}

struct CanopenRig {
  explicit CanopenRig(const robot::RobotModel& robot, const std::string& extra = "",
                      bool bring_up = true)
      : model(robot) {
    const auto& am = model.arms[0];
    auto c = hal::socketcan::parse_canopen_config(canopen_yaml(am.chain.dof(), extra), "test.yaml");
    EXPECT_TRUE(c.has_value()) << c.error().message;
    config = *c;
    auto pair = hal::socketcan::SocketPairTransport::create_pair("test");
    EXPECT_TRUE(pair.has_value());
    std::vector<hal::socketcan::EmulatedDriveParams> drives;
    for (int j = 0; j < am.chain.dof(); ++j) {
      hal::socketcan::EmulatedDriveParams p;
      p.node = j + 1;
      p.initial_position = config.arms[0].joints[static_cast<std::size_t>(j)].units.to_counts(
          am.home[static_cast<std::size_t>(j)]);
      drives.push_back(p);
    }
    auto emu = std::make_unique<hal::socketcan::DriveEmulator>(std::move(pair->second), drives);
    emulator = emu.get();
    emu->start();
    arm = std::make_unique<hal::socketcan::CanopenArm>(std::move(pair->first), config,
                                                       config.arms[0], am);
    arm->attach_emulator(std::move(emu));
    if (bring_up) {
      auto r = arm->bring_up();
      EXPECT_TRUE(r.has_value()) << r.error().message;
    }
    cmd.dof = am.chain.dof();
  }

  static void sleep_ms(double ms) {
    timespec ts{0, static_cast<long>(ms * 1e6)};
    nanosleep(&ts, nullptr);
  }
  // One cycle by hand: read, write (when `write`), sleep 1 ms.
  hal::HalStatus cycle(bool write = true) {
    last = arm->read(state);
    if (write) arm->write(cmd);
    sleep_ms(1.0);
    return last;
  }
  // Cycles until pred() or timeout_s; true if pred() became true.
  bool until(const std::function<bool()>& pred, double timeout_s = 20.0, bool write = true) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      cycle(write);
      if (pred()) return true;
    }
    return false;
  }
  bool enable_all() {
    arm->enable();
    return until([&] { return state.state == hal::DeviceState::kEnabled; });
  }

  const robot::RobotModel& model;
  hal::socketcan::CanopenConfig config;
  hal::socketcan::DriveEmulator* emulator = nullptr;
  std::unique_ptr<hal::socketcan::CanopenArm> arm;
  hal::ArmState state{};
  hal::JointVelocityCommand cmd{};
  hal::HalStatus last = hal::HalStatus::kStale;
};

}  // namespace sai::test
