#include "hal/socketcan/canopen.hpp"

#include <cstdio>

namespace sai::hal::socketcan {

const char* to_string(NmtCommand c) {
  switch (c) {
    case NmtCommand::kStart:
      return "start";
    case NmtCommand::kStop:
      return "stop";
    case NmtCommand::kPreOperational:
      return "enter pre-operational";
    case NmtCommand::kResetNode:
      return "reset node";
    case NmtCommand::kResetCommunication:
      return "reset communication";
  }
  return "unknown command";
}

const char* to_string(NmtState s) {
  switch (s) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
    case NmtState::kUnknown:
      return "unknown";
  }
  return "unknown";
}

CanFrame nmt_frame(NmtCommand c, int node) {
  return make_frame(kCobNmt, {static_cast<std::uint8_t>(c), static_cast<std::uint8_t>(node)});
}

const char* describe_abort(std::uint32_t code) {
  switch (code) {
    case kAbortToggle:
      return "toggle bit not alternated";
    case kAbortTimeout:
      return "SDO protocol timed out";
    case kAbortCommand:
      return "client/server command specifier not valid or unknown";
    case 0x05040002:
      return "invalid block size";
    case 0x05040005:
      return "out of memory";
    case kAbortUnsupported:
      return "unsupported access to an object";
    case kAbortWriteOnly:
      return "attempt to read a write only object";
    case kAbortReadOnly:
      return "attempt to write a read only object";
    case kAbortNoObject:
      return "object does not exist in the object dictionary";
    case kAbortNotMappable:
      return "object cannot be mapped to the PDO";
    case kAbortPdoLength:
      return "the number and length of the objects to be mapped would exceed PDO length";
    case kAbortParamIncompatible:
      return "general parameter incompatibility";
    case 0x06040047:
      return "general internal incompatibility in the device";
    case kAbortHardware:
      return "access failed due to a hardware error";
    case kAbortLength:
      return "data type does not match, length of service parameter does not match";
    case kAbortLengthHigh:
      return "data type does not match, length of service parameter too high";
    case kAbortLengthLow:
      return "data type does not match, length of service parameter too low";
    case kAbortNoSubindex:
      return "sub-index does not exist";
    case kAbortInvalidValue:
      return "invalid value for parameter";
    case kAbortValueHigh:
      return "value of parameter written too high";
    case kAbortValueLow:
      return "value of parameter written too low";
    case 0x06090036:
      return "maximum value is less than minimum value";
    case kAbortGeneral:
      return "general error";
    case kAbortTransfer:
      return "data cannot be transferred or stored to the application";
    case kAbortLocalControl:
      return "data cannot be transferred or stored because of local control";
    case kAbortDeviceState:
      return "data cannot be transferred or stored because of the present device state";
    case 0x08000023:
      return "object dictionary dynamic generation fails or no object dictionary is present";
    case 0x08000024:
      return "no data available";
  }
  return "unknown abort code";
}

const char* to_string(DriveState s) {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case DriveState::kSwitchOnDisabled:
      return "switch on disabled";
    case DriveState::kReadyToSwitchOn:
      return "ready to switch on";
    case DriveState::kSwitchedOn:
      return "switched on";
    case DriveState::kOperationEnabled:
      return "operation enabled";
    case DriveState::kQuickStopActive:
      return "quick stop active";
    case DriveState::kFaultReactionActive:
      return "fault reaction active";
    case DriveState::kFault:
      return "fault";
  }
  return "unknown";
}

DriveState decode_statusword(std::uint16_t sw) {
  if ((sw & 0x4F) == 0x00) return DriveState::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return DriveState::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return DriveState::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return DriveState::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return DriveState::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return DriveState::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return DriveState::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return DriveState::kFault;
  return DriveState::kNotReadyToSwitchOn;  // undefined pattern: treat as not ready
}

std::uint16_t statusword_for(DriveState s) {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return 0x0000;
    case DriveState::kSwitchOnDisabled:
      return 0x0040;
    case DriveState::kReadyToSwitchOn:
      return 0x0021 | 0x0010;
    case DriveState::kSwitchedOn:
      return 0x0023 | 0x0010;
    case DriveState::kOperationEnabled:
      return 0x0027 | 0x0010;
    case DriveState::kQuickStopActive:
      return 0x0007 | 0x0010;
    case DriveState::kFaultReactionActive:
      return 0x000F | 0x0010;
    case DriveState::kFault:
      return 0x0008;
  }
  return 0;
}

std::uint16_t next_controlword(DriveState s, bool enable, bool quick_stop) {
  if (!enable) {
    switch (s) {
      case DriveState::kOperationEnabled:
      case DriveState::kSwitchedOn:
      case DriveState::kReadyToSwitchOn:
        return kCwShutdown;  // transitions 8 / 6: back to Ready to Switch On (power stage off)
      case DriveState::kQuickStopActive:
        return kCwQuickStop;  // let the quick stop finish; the drive leaves it by itself
      default:
        return kCwShutdown;
    }
  }
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
    case DriveState::kSwitchOnDisabled:
      return kCwShutdown;  // transition 2
    case DriveState::kReadyToSwitchOn:
      return quick_stop ? kCwShutdown : kCwSwitchOn;  // transition 3
    case DriveState::kSwitchedOn:
      return quick_stop ? kCwSwitchOn : kCwEnableOperation;  // transition 4
    case DriveState::kOperationEnabled:
      return quick_stop ? kCwQuickStop : kCwEnableOperation;  // transition 11 when stopping
    case DriveState::kQuickStopActive:
      return quick_stop ? kCwQuickStop : kCwEnableOperation;  // transition 16 when released
    case DriveState::kFaultReactionActive:
    case DriveState::kFault:
      return kCwDisableVoltage;
  }
  return kCwDisableVoltage;
}

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::kNone:
      return "none";
    case FaultKind::kHeartbeat:
      return "heartbeat timeout";
    case FaultKind::kNodeState:
      return "node left operational";
    case FaultKind::kEmcy:
      return "emergency";
    case FaultKind::kDriveFault:
      return "drive fault";
    case FaultKind::kTpdoMissing:
      return "TPDO missing";
    case FaultKind::kBusOff:
      return "bus-off";
    case FaultKind::kEnableTimeout:
      return "enable timeout";
    case FaultKind::kTransport:
      return "transport error";
  }
  return "unknown";
}

const char* describe_emcy_class(std::uint16_t c) {
  if (c == 0) return "error reset / no error";
  switch (c >> 12) {
    case 0x1:
      return "generic error";
    case 0x2:
      return "current";
    case 0x3:
      return "voltage";
    case 0x4:
      return "temperature";
    case 0x5:
      return "device hardware";
    case 0x6:
      return "device software";
    case 0x7:
      return "additional modules";
    case 0x8:
      if ((c & 0xFF00) == 0x8100) return "communication";
      if ((c & 0xFF00) == 0x8200) return "protocol error";
      return "monitoring";
    case 0x9:
      return "external error";
    case 0xF:
      return "additional functions";
    case 0xFF:
      return "device specific";
  }
  return (c & 0xFF00) == 0xFF00 ? "device specific" : "unknown class";
}

std::string describe_fault_code(std::uint32_t code) {
  if (code == 0) return "none";
  char buf[160];
  const int node = fault_node(code);
  const std::uint16_t d = fault_detail(code);
  switch (fault_kind(code)) {
    case FaultKind::kHeartbeat:
      std::snprintf(buf, sizeof(buf), "heartbeat of node %d missing", node);
      break;
    case FaultKind::kNodeState:
      std::snprintf(buf, sizeof(buf), "node %d left operational (now %s)", node,
                    to_string(static_cast<NmtState>(d)));
      break;
    case FaultKind::kEmcy:
      std::snprintf(buf, sizeof(buf), "EMCY from node %d: error code 0x%04X (%s)", node, d,
                    describe_emcy_class(d));
      break;
    case FaultKind::kDriveFault:
      std::snprintf(buf, sizeof(buf), "drive of node %d in fault: error code 0x%04X (%s)", node, d,
                    describe_emcy_class(d));
      break;
    case FaultKind::kTpdoMissing:
      std::snprintf(buf, sizeof(buf), "TPDOs of node %d missing for %u consecutive cycles", node,
                    static_cast<unsigned>(d));
      break;
    case FaultKind::kBusOff:
      std::snprintf(buf, sizeof(buf), "CAN bus-off");
      break;
    case FaultKind::kEnableTimeout:
      std::snprintf(buf, sizeof(buf),
                    "drive of node %d did not reach operation enabled (stuck in %s)", node,
                    to_string(static_cast<DriveState>(d)));
      break;
    case FaultKind::kTransport:
      std::snprintf(buf, sizeof(buf), "CAN transport refused %u frames in a row",
                    static_cast<unsigned>(d));
      break;
    default:
      std::snprintf(buf, sizeof(buf), "unknown canopen fault 0x%08X", code);
  }
  return buf;
}

std::string describe_frame(const CanFrame& f) {
  char head[64];
  char data[32] = "";
  int k = 0;
  for (int i = 0; i < f.can_dlc && i < 8; ++i) {
    k += std::snprintf(data + k, sizeof(data) - static_cast<std::size_t>(k), "%02X ", f.data[i]);
  }
  char what[200] = "";
  if (is_error_frame(f)) {
    const std::uint32_t cls = f.can_id & CAN_ERR_MASK;
    std::snprintf(head, sizeof(head), "ERR   [%d] %-24s", f.can_dlc, data);
    std::snprintf(what, sizeof(what), "error frame:%s%s%s%s%s", (cls & 0x40) ? " bus-off" : "",
                  (cls & 0x04) ? (f.data[1] & 0x30
                                      ? " controller error-passive"
                                      : (f.data[1] & 0x0C ? " controller warning" : " controller"))
                               : "",
                  (cls & 0x100) ? " restarted" : "", (cls & 0x20) ? " no-ack" : "",
                  (cls & 0x08) ? " protocol violation" : "");
    return std::string(head) + " " + what;
  }
  const std::uint32_t id = cob_id(f);
  std::snprintf(head, sizeof(head), "0x%03X [%d] %-24s", id, f.can_dlc, data);
  const int node = static_cast<int>(id & 0x7F);
  const std::uint32_t fn = id & 0x780;
  if (id == kCobNmt) {
    if (f.can_dlc >= 2) {
      std::snprintf(what, sizeof(what), "NMT %s %s%d",
                    to_string(static_cast<NmtCommand>(f.data[0])),
                    f.data[1] == 0 ? "all nodes" : "node ", f.data[1] == 0 ? 0 : f.data[1]);
      if (f.data[1] == 0) what[std::char_traits<char>::length(what) - 1] = '\0';
    } else {
      std::snprintf(what, sizeof(what), "NMT (malformed: %d bytes)", f.can_dlc);
    }
  } else if (id == kCobSync) {
    std::snprintf(what, sizeof(what), "SYNC");
  } else if (fn == kCobEmcy && node != 0) {
    if (f.can_dlc >= 3) {
      const std::uint16_t ec = get_u16(f.data);
      std::snprintf(what, sizeof(what),
                    "EMCY node %d: error code 0x%04X (%s), register 0x%02X, manufacturer "
                    "%02X %02X %02X %02X %02X",
                    node, ec, describe_emcy_class(ec), f.data[2], f.data[3], f.data[4], f.data[5],
                    f.data[6], f.data[7]);
    }
  } else if (fn == 0x180 || fn == 0x280 || fn == 0x380 || fn == 0x480) {
    std::snprintf(what, sizeof(what), "TPDO%u node %d", ((fn - 0x180) >> 8) + 1, node);
  } else if (fn == 0x200 || fn == 0x300 || fn == 0x400 || fn == 0x500) {
    std::snprintf(what, sizeof(what), "RPDO%u node %d", ((fn - 0x200) >> 8) + 1, node);
  } else if (fn == kCobSdoRx || fn == kCobSdoTx) {
    const bool req = fn == kCobSdoRx;
    const std::uint8_t cs = f.data[0] >> 5;
    const std::uint16_t idx = get_u16(f.data + 1);
    const std::uint8_t sub = f.data[3];
    const char* dir = req ? "SDO request to" : "SDO response from";
    if (cs == kSdoCsAbort) {
      const std::uint32_t ac = get_u32(f.data + 4);
      std::snprintf(what, sizeof(what), "%s node %d: abort 0x%04X:%02X code 0x%08X (%s)", dir, node,
                    idx, sub, ac, describe_abort(ac));
    } else if (req && cs == kSdoCcsInitUpload) {
      std::snprintf(what, sizeof(what), "%s node %d: upload 0x%04X:%02X", dir, node, idx, sub);
    } else if (req && cs == kSdoCcsInitDownload) {
      if (f.data[0] & 0x02) {
        const int n = (f.data[0] & 0x01) ? 4 - ((f.data[0] >> 2) & 3) : 4;
        std::uint32_t v = 0;
        for (int i = 0; i < n; ++i) v |= static_cast<std::uint32_t>(f.data[4 + i]) << (8 * i);
        std::snprintf(what, sizeof(what), "%s node %d: download 0x%04X:%02X = 0x%X (%d bytes)", dir,
                      node, idx, sub, v, n);
      } else {
        std::snprintf(what, sizeof(what), "%s node %d: segmented download 0x%04X:%02X, %u bytes",
                      dir, node, idx, sub, get_u32(f.data + 4));
      }
    } else if (!req && cs == kSdoScsInitUpload) {
      std::snprintf(what, sizeof(what), "%s node %d: 0x%04X:%02X %s", dir, node, idx, sub,
                    (f.data[0] & 0x02) ? "expedited data" : "segmented upload follows");
    } else if (!req && cs == kSdoScsInitDownload) {
      std::snprintf(what, sizeof(what), "%s node %d: 0x%04X:%02X written", dir, node, idx, sub);
    } else {
      std::snprintf(what, sizeof(what), "%s node %d: segment (toggle %d)", dir, node,
                    (f.data[0] >> 4) & 1);
    }
  } else if (fn == kCobHeartbeat) {
    const auto st = static_cast<NmtState>(f.data[0] & 0x7F);
    std::snprintf(
        what, sizeof(what), "%s node %d%s%s", st == NmtState::kBootUp ? "boot-up" : "heartbeat",
        node, st == NmtState::kBootUp ? "" : ": ", st == NmtState::kBootUp ? "" : to_string(st));
  } else {
    std::snprintf(what, sizeof(what), "(not a CANopen pre-defined COB-ID)");
  }
  return std::string(head) + " " + what;
}

}  // namespace sai::hal::socketcan
