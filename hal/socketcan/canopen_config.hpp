// Configuration of the canopen HAL backend (config/hal/*.yaml, format in docs/canopen.md):
// the interface (`can0`, `vcan0`, or `emulator` for drives emulated in-process), the mode of
// operation, heartbeat / boot / SDO / enable timings, PDO numbers, and per joint the node id and
// units (encoder counts per motor revolution, gear ratio, direction, offset). Every error names
// the file and the field. JointUnits converts counts <-> rad and rad/s.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::hal::socketcan {

// counts = direction * (q - offset) * counts_per_rad;  q = direction * counts / counts_per_rad +
// offset
struct JointUnits {
  double counts_per_rev = 4096;  // encoder increments per motor revolution (0x608F)
  double gear_ratio = 1.0;       // motor revolutions per joint revolution (0x6091)
  int direction = 1;             // +1 or -1
  double offset_rad = 0.0;       // joint angle at encoder count 0
  double counts_per_rad() const { return counts_per_rev * gear_ratio / (2.0 * M_PI); }
  std::int32_t to_counts(double q) const {
    return static_cast<std::int32_t>(std::lround(direction * (q - offset_rad) * counts_per_rad()));
  }
  double from_counts(std::int32_t c) const {
    return direction * static_cast<double>(c) / counts_per_rad() + offset_rad;
  }
  std::int32_t to_counts_per_s(double v) const {
    return static_cast<std::int32_t>(std::lround(direction * v * counts_per_rad()));
  }
  double from_counts_per_s(std::int32_t c) const {
    return direction * static_cast<double>(c) / counts_per_rad();
  }
};

struct JointDrive {
  int node = 0;  // 1..127
  JointUnits units;
  double rated_torque_nm = 10.0;  // 0x6077 is per mille of this
};

enum class QuickStopOn : std::uint8_t { kEstop = 0, kHold, kNever };
enum class BringUpReset : std::uint8_t { kCommunication = 0, kNode, kNone };

struct EmulatorOptions {
  double motor_tau_s = 0.005;  // first-order velocity lag of the emulated motors
};

struct CanopenArmConfig {
  std::string name;  // arm of the robot model it drives; empty = by position
  std::string interface;
  std::vector<JointDrive> joints;
};

struct CanopenConfig {
  std::string file;
  std::string interface = "emulator";
  int bitrate = 1000000;
  std::int8_t mode = 9;   // 9 = cyclic synchronous velocity, 8 = cyclic synchronous position
  int heartbeat_ms = 50;  // producer time written to 0x1017
  int heartbeat_timeout_ms = 200;  // consumer: no heartbeat this long -> Fault
  int boot_timeout_ms = 2000;
  int sdo_timeout_ms = 200;
  int tpdo_miss_limit = 20;  // consecutive cycles without a node's TPDOs -> Fault
  int enable_timeout_ms = 1000;
  int fault_reset_grace_ms = 200;  // after a reset, a drive has this long to leave Fault
  QuickStopOn quick_stop = QuickStopOn::kEstop;
  double quick_stop_decel = 10.0;  // rad/s^2 at the joint, written to 0x6085
  BringUpReset reset = BringUpReset::kCommunication;
  int rpdo = 1;           // RPDO number: controlword + target velocity (CSV) or position (CSP)
  int tpdo_state = 1;     // TPDO number: statusword + position actual + torque actual
  int tpdo_velocity = 2;  // TPDO number: velocity actual + error code
  EmulatorOptions emulator;
  std::vector<CanopenArmConfig> arms;
};

Result<CanopenConfig> load_canopen_config(const std::filesystem::path& file);
Result<CanopenConfig> parse_canopen_config(const std::string& text, const std::string& source);
// The entry of `config.arms` that drives arm `arm_index` of `robot` (by name, else by position),
// checked against the arm's joint count.
Result<const CanopenArmConfig*> arm_config_for(const CanopenConfig& config,
                                               const robot::RobotModel& robot, int arm_index);

// Frames per servo cycle and bus load for `drives` drives with this config's PDO layout.
struct BusLoad {
  int frames_per_cycle = 0;
  int bits_per_cycle = 0;      // worst-case bit stuffing
  int bits_per_cycle_min = 0;  // no stuffing
  double load = 0.0;           // fraction of the bitrate at `rate_hz`, worst case
  double max_rate_hz = 0.0;    // highest cycle rate at 100 % load, worst case
};
BusLoad bus_load(int drives, double rate_hz, int bitrate);

}  // namespace sai::hal::socketcan
