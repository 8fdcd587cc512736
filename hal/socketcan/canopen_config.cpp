#include "hal/socketcan/canopen_config.hpp"

#include <set>

#include "hal/socketcan/can_transport.hpp"
#include "shared/config/yaml_util.hpp"

namespace sai::hal::socketcan {
namespace {

#define TRY_ASSIGN(var, expr)                        \
  do {                                               \
    auto tmp_ = (expr);                              \
    if (!tmp_) return std::unexpected(tmp_.error()); \
    var = *tmp_;                                     \
  } while (0)

Result<int> int_in(const config::Node& n, const std::string& key, int fallback, int lo, int hi) {
  auto v = n.get_int(key, fallback);
  if (!v) return v;
  if (*v < lo || *v > hi) {
    auto c = n.child(key);
    return std::unexpected((c ? *c : n)
                               .error(ErrorCode::kInvalidArgument,
                                      std::to_string(*v) + " is outside " + std::to_string(lo) +
                                          ".." + std::to_string(hi)));
  }
  return v;
}

Result<CanopenConfig> parse(const config::Node& root) {
  CanopenConfig c;
  c.file = root.file();
  if (auto k = root.expect_keys({"canopen"}); !k) return std::unexpected(k.error());
  auto co_r = root.child("canopen");
  if (!co_r) return std::unexpected(co_r.error());
  const config::Node co = *co_r;
  if (auto k =
          co.expect_keys({"interface", "bitrate", "mode", "heartbeat_ms", "heartbeat_timeout_ms",
                          "boot_timeout_ms", "sdo_timeout_ms", "tpdo_miss_limit",
                          "enable_timeout_ms", "fault_reset_grace_ms", "quick_stop",
                          "quick_stop_decel", "reset", "pdo", "emulator", "arms"});
      !k) {
    return std::unexpected(k.error());
  }
  TRY_ASSIGN(c.interface, co.get_string("interface", "emulator"));
  if (c.interface.empty() || c.interface.size() > 15) {
    return std::unexpected(
        (*co.child("interface"))
            .error(ErrorCode::kInvalidArgument,
                   "'" + c.interface +
                       "' is not an interface name (1..15 characters: can0, vcan0, emulator)"));
  }
  TRY_ASSIGN(c.bitrate, int_in(co, "bitrate", 1000000, 10000, 1000000));
  std::string mode;
  TRY_ASSIGN(mode, co.get_string("mode", "csv"));
  if (mode == "csv" || mode == "9") {
    c.mode = 9;
  } else if (mode == "csp" || mode == "8") {
    c.mode = 8;
  } else {
    return std::unexpected(
        (*co.child("mode"))
            .error(ErrorCode::kInvalidArgument,
                   "unknown mode '" + mode +
                       "'; use csv (cyclic synchronous velocity, 9) or csp (8)"));
  }
  TRY_ASSIGN(c.heartbeat_ms, int_in(co, "heartbeat_ms", 50, 1, 65535));
  TRY_ASSIGN(c.heartbeat_timeout_ms,
             int_in(co, "heartbeat_timeout_ms", 4 * c.heartbeat_ms, 1, 65535));
  if (c.heartbeat_timeout_ms <= c.heartbeat_ms) {
    return std::unexpected(
        (*co.child("heartbeat_timeout_ms"))
            .error(ErrorCode::kInvalidArgument,
                   std::to_string(c.heartbeat_timeout_ms) + " ms must exceed heartbeat_ms (" +
                       std::to_string(c.heartbeat_ms) + " ms), or every heartbeat would be late"));
  }
  TRY_ASSIGN(c.boot_timeout_ms, int_in(co, "boot_timeout_ms", 2000, 1, 60000));
  TRY_ASSIGN(c.sdo_timeout_ms, int_in(co, "sdo_timeout_ms", 200, 1, 10000));
  TRY_ASSIGN(c.tpdo_miss_limit, int_in(co, "tpdo_miss_limit", 20, 1, 10000));
  TRY_ASSIGN(c.enable_timeout_ms, int_in(co, "enable_timeout_ms", 1000, 1, 60000));
  TRY_ASSIGN(c.fault_reset_grace_ms, int_in(co, "fault_reset_grace_ms", 200, 1, 60000));
  std::string qs;
  TRY_ASSIGN(qs, co.get_string("quick_stop", "estop"));
  if (qs == "estop") {
    c.quick_stop = QuickStopOn::kEstop;
  } else if (qs == "hold") {
    c.quick_stop = QuickStopOn::kHold;
  } else if (qs == "never") {
    c.quick_stop = QuickStopOn::kNever;
  } else {
    return std::unexpected((*co.child("quick_stop"))
                               .error(ErrorCode::kInvalidArgument,
                                      "unknown value '" + qs + "'; use estop, hold or never"));
  }
  TRY_ASSIGN(c.quick_stop_decel, co.get_double("quick_stop_decel", 10.0));
  if (c.quick_stop_decel <= 0.0) {
    return std::unexpected(
        (*co.child("quick_stop_decel")).error(ErrorCode::kInvalidArgument, "must be > 0 rad/s^2"));
  }
  std::string reset;
  TRY_ASSIGN(reset, co.get_string("reset", "communication"));
  if (reset == "communication") {
    c.reset = BringUpReset::kCommunication;
  } else if (reset == "node") {
    c.reset = BringUpReset::kNode;
  } else if (reset == "none") {
    c.reset = BringUpReset::kNone;
  } else {
    return std::unexpected(
        (*co.child("reset"))
            .error(ErrorCode::kInvalidArgument,
                   "unknown value '" + reset + "'; use communication, node or none"));
  }
  if (co.has("pdo")) {
    auto pdo = *co.child("pdo");
    if (auto k = pdo.expect_keys({"rpdo", "tpdo_state", "tpdo_velocity"}); !k)
      return std::unexpected(k.error());
    TRY_ASSIGN(c.rpdo, int_in(pdo, "rpdo", 1, 1, 4));
    TRY_ASSIGN(c.tpdo_state, int_in(pdo, "tpdo_state", 1, 1, 4));
    TRY_ASSIGN(c.tpdo_velocity, int_in(pdo, "tpdo_velocity", 2, 1, 4));
    if (c.tpdo_state == c.tpdo_velocity) {
      return std::unexpected(
          (*pdo.child("tpdo_velocity"))
              .error(ErrorCode::kInvalidArgument,
                     "must differ from tpdo_state (" + std::to_string(c.tpdo_state) + ")"));
    }
  }
  if (co.has("emulator")) {
    auto em = *co.child("emulator");
    if (auto k = em.expect_keys({"motor_tau_s"}); !k) return std::unexpected(k.error());
    TRY_ASSIGN(c.emulator.motor_tau_s, em.get_double("motor_tau_s", 0.005));
    if (c.emulator.motor_tau_s <= 0.0 || c.emulator.motor_tau_s > 1.0) {
      return std::unexpected(
          (*em.child("motor_tau_s")).error(ErrorCode::kInvalidArgument, "must be in (0, 1] s"));
    }
  }
  auto arms_r = co.child("arms");
  if (!arms_r) return std::unexpected(arms_r.error());
  const config::Node arms = *arms_r;
  if (!arms.is_sequence() || arms.size() == 0) {
    return std::unexpected(arms.error(ErrorCode::kInvalidArgument,
                                      "expected a list of arms, each with a list of joints"));
  }
  std::set<std::string> buses;
  for (std::size_t a = 0; a < arms.size(); ++a) {
    const config::Node an = *arms.at(a);
    if (auto k = an.expect_keys({"name", "interface", "joints"}); !k)
      return std::unexpected(k.error());
    CanopenArmConfig ac;
    TRY_ASSIGN(ac.name, an.get_string("name", ""));
    TRY_ASSIGN(ac.interface, an.get_string("interface", c.interface));
    if (ac.interface != "emulator" && !buses.insert(ac.interface).second) {
      return std::unexpected((*an.child("interface"))
                                 .error(ErrorCode::kUnsupported,
                                        "interface '" + ac.interface +
                                            "' is already used by another arm: one arm per bus"));
    }
    auto joints_r = an.child("joints");
    if (!joints_r) return std::unexpected(joints_r.error());
    const config::Node joints = *joints_r;
    if (!joints.is_sequence() || joints.size() == 0) {
      return std::unexpected(joints.error(ErrorCode::kInvalidArgument,
                                          "expected a list of joints {node, counts_per_rev, ...}"));
    }
    std::set<int> nodes;
    for (std::size_t j = 0; j < joints.size(); ++j) {
      const config::Node jn = *joints.at(j);
      if (auto k = jn.expect_keys(
              {"node", "counts_per_rev", "gear_ratio", "direction", "offset", "rated_torque"});
          !k) {
        return std::unexpected(k.error());
      }
      JointDrive d;
      TRY_ASSIGN(d.node, jn.required_int("node"));
      if (d.node < 1 || d.node > 127) {
        return std::unexpected(
            (*jn.child("node"))
                .error(ErrorCode::kInvalidArgument,
                       "node id " + std::to_string(d.node) + " is outside 1..127"));
      }
      if (!nodes.insert(d.node).second) {
        return std::unexpected(
            (*jn.child("node"))
                .error(ErrorCode::kInvalidArgument,
                       "node id " + std::to_string(d.node) + " is used by two joints of this arm"));
      }
      TRY_ASSIGN(d.units.counts_per_rev, jn.get_double("counts_per_rev", 4096));
      if (d.units.counts_per_rev < 1.0 || d.units.counts_per_rev > 4294967295.0 ||
          d.units.counts_per_rev != std::floor(d.units.counts_per_rev)) {
        return std::unexpected((*jn.child("counts_per_rev"))
                                   .error(ErrorCode::kInvalidArgument,
                                          "must be a whole number of encoder increments >= 1"));
      }
      TRY_ASSIGN(d.units.gear_ratio, jn.get_double("gear_ratio", 1.0));
      if (d.units.gear_ratio <= 0.0 || d.units.gear_ratio > 1e5) {
        return std::unexpected((*jn.child("gear_ratio"))
                                   .error(ErrorCode::kInvalidArgument,
                                          "must be in (0, 100000] (motor turns per joint turn)"));
      }
      TRY_ASSIGN(d.units.direction, jn.get_int("direction", 1));
      if (d.units.direction != 1 && d.units.direction != -1) {
        return std::unexpected(
            (*jn.child("direction")).error(ErrorCode::kInvalidArgument, "must be 1 or -1"));
      }
      TRY_ASSIGN(d.units.offset_rad, jn.get_double("offset", 0.0));
      TRY_ASSIGN(d.rated_torque_nm, jn.get_double("rated_torque", 10.0));
      if (d.rated_torque_nm <= 0.0) {
        return std::unexpected(
            (*jn.child("rated_torque")).error(ErrorCode::kInvalidArgument, "must be > 0 Nm"));
      }
      ac.joints.push_back(d);
    }
    c.arms.push_back(std::move(ac));
  }
  return c;
}

}  // namespace

Result<CanopenConfig> load_canopen_config(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  return parse(*root);
}

Result<CanopenConfig> parse_canopen_config(const std::string& text, const std::string& source) {
  auto root = config::Node::load_string(text, source);
  if (!root) return std::unexpected(root.error());
  return parse(*root);
}

Result<const CanopenArmConfig*> arm_config_for(const CanopenConfig& c,
                                               const robot::RobotModel& robot, int arm_index) {
  const auto& arm = robot.arms[static_cast<std::size_t>(arm_index)];
  const CanopenArmConfig* found = nullptr;
  for (const auto& a : c.arms) {
    if (!a.name.empty() && a.name == arm.name) found = &a;
  }
  if (found == nullptr && static_cast<std::size_t>(arm_index) < c.arms.size() &&
      c.arms[static_cast<std::size_t>(arm_index)].name.empty()) {
    found = &c.arms[static_cast<std::size_t>(arm_index)];
  }
  if (found == nullptr) {
    return make_error(ErrorCode::kNotFound, c.file + ": canopen.arms: no entry for arm '" +
                                                arm.name + "' (arm " + std::to_string(arm_index) +
                                                " of robot '" + robot.name +
                                                "'); add one with name: " + arm.name);
  }
  if (static_cast<int>(found->joints.size()) != arm.chain.dof()) {
    return make_error(ErrorCode::kInvalidArgument,
                      c.file + ": canopen.arms[" + std::to_string(found - c.arms.data()) +
                          "].joints: " + std::to_string(found->joints.size()) +
                          " joints, but arm '" + arm.name + "' of robot '" + robot.name + "' has " +
                          std::to_string(arm.chain.dof()) + "; give one drive per joint");
  }
  return found;
}

BusLoad bus_load(int drives, double rate_hz, int bitrate) {
  // Per cycle: SYNC (0 bytes); per drive RPDO (controlword + 32-bit target: 6 bytes), TPDO state
  // (statusword + position + torque: 8 bytes), TPDO velocity (velocity + error code: 6 bytes).
  BusLoad b;
  b.frames_per_cycle = 1 + 3 * drives;
  b.bits_per_cycle = frame_bits(0, true) +
                     drives * (frame_bits(6, true) + frame_bits(8, true) + frame_bits(6, true));
  b.bits_per_cycle_min =
      frame_bits(0, false) +
      drives * (frame_bits(6, false) + frame_bits(8, false) + frame_bits(6, false));
  b.load = static_cast<double>(b.bits_per_cycle) * rate_hz / static_cast<double>(bitrate);
  b.max_rate_hz = static_cast<double>(bitrate) / static_cast<double>(b.bits_per_cycle);
  return b;
}

}  // namespace sai::hal::socketcan
