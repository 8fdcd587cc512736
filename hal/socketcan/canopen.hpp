// CANopen (CiA 301) and CiA 402 vocabulary shared by the master, the drive emulator and the
// sai-canopen tool: COB-IDs of the pre-defined connection set, NMT command specifiers and
// states, SDO command specifiers and abort codes, the 402 statusword/controlword state machine,
// the fault codes the canopen HAL reports, and a one-line decoder of any frame (for `dump`).
#pragma once

#include <cstdint>
#include <string>

#include "hal/socketcan/can_transport.hpp"

namespace sai::hal::socketcan {

// --- COB-IDs (pre-defined connection set) ---
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;       // + node
inline constexpr std::uint32_t kCobTpdo1 = 0x180;      // + node; TPDOn = 0x180 + 0x100 (n-1)
inline constexpr std::uint32_t kCobRpdo1 = 0x200;      // + node; RPDOn = 0x200 + 0x100 (n-1)
inline constexpr std::uint32_t kCobSdoTx = 0x580;      // server -> client, + node
inline constexpr std::uint32_t kCobSdoRx = 0x600;      // client -> server, + node
inline constexpr std::uint32_t kCobHeartbeat = 0x700;  // + node
inline constexpr std::uint32_t tpdo_cob(int pdo, int node) {
  return kCobTpdo1 + 0x100u * static_cast<std::uint32_t>(pdo - 1) +
         static_cast<std::uint32_t>(node);
}
inline constexpr std::uint32_t rpdo_cob(int pdo, int node) {
  return kCobRpdo1 + 0x100u * static_cast<std::uint32_t>(pdo - 1) +
         static_cast<std::uint32_t>(node);
}

// --- NMT ---
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
  kUnknown = 0xFF,
};
const char* to_string(NmtCommand c);
const char* to_string(NmtState s);
CanFrame nmt_frame(NmtCommand c, int node);  // node 0 = all nodes

// --- SDO ---
inline constexpr std::uint8_t kSdoCcsDownloadSegment = 0;
inline constexpr std::uint8_t kSdoCcsInitDownload = 1;
inline constexpr std::uint8_t kSdoCcsInitUpload = 2;
inline constexpr std::uint8_t kSdoCcsUploadSegment = 3;
inline constexpr std::uint8_t kSdoCsAbort = 4;
inline constexpr std::uint8_t kSdoScsUploadSegment = 0;
inline constexpr std::uint8_t kSdoScsDownloadSegment = 1;
inline constexpr std::uint8_t kSdoScsInitUpload = 2;
inline constexpr std::uint8_t kSdoScsInitDownload = 3;

inline constexpr std::uint32_t kAbortToggle = 0x05030000;
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommand = 0x05040001;
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042;
inline constexpr std::uint32_t kAbortParamIncompatible = 0x06040043;
inline constexpr std::uint32_t kAbortHardware = 0x06060000;
inline constexpr std::uint32_t kAbortLength = 0x06070010;
inline constexpr std::uint32_t kAbortLengthHigh = 0x06070012;
inline constexpr std::uint32_t kAbortLengthLow = 0x06070013;
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortInvalidValue = 0x06090030;
inline constexpr std::uint32_t kAbortValueHigh = 0x06090031;
inline constexpr std::uint32_t kAbortValueLow = 0x06090032;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortTransfer = 0x08000020;
inline constexpr std::uint32_t kAbortLocalControl = 0x08000021;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;
// Text of a CiA 301 SDO abort code ("object does not exist in the object dictionary").
const char* describe_abort(std::uint32_t code);

// --- CiA 402 ---
inline constexpr std::uint16_t kObjControlword = 0x6040;
inline constexpr std::uint16_t kObjStatusword = 0x6041;
inline constexpr std::uint16_t kObjModes = 0x6060;
inline constexpr std::uint16_t kObjModesDisplay = 0x6061;
inline constexpr std::uint16_t kObjErrorCode = 0x603F;
inline constexpr std::uint16_t kObjPositionActual = 0x6064;
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;
inline constexpr std::uint16_t kObjTorqueActual = 0x6077;
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;
inline constexpr std::uint16_t kObjSoftwareLimits = 0x607D;
inline constexpr std::uint16_t kObjMaxProfileVelocity = 0x607F;
inline constexpr std::uint16_t kObjQuickStopDecel = 0x6085;
inline constexpr std::uint16_t kObjEncoderResolution = 0x608F;
inline constexpr std::uint16_t kObjGearRatio = 0x6091;
inline constexpr std::uint16_t kObjTargetVelocity = 0x60FF;
inline constexpr std::int8_t kModeCsp = 8;
inline constexpr std::int8_t kModeCsv = 9;

enum class DriveState : std::uint8_t {
  kNotReadyToSwitchOn = 0,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
const char* to_string(DriveState s);
DriveState decode_statusword(std::uint16_t sw);
std::uint16_t statusword_for(DriveState s);  // the state bits (voltage enabled set when on)

inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;
inline constexpr std::uint16_t kSwWarning = 0x0080;
inline constexpr std::uint16_t kSwRemote = 0x0200;
inline constexpr std::uint16_t kSwTargetReached = 0x0400;
inline constexpr std::uint16_t kSwInternalLimit = 0x0800;

// Master side of the 402 state machine: the controlword that moves a drive in state `s` one
// transition towards Operation Enabled (enable) or Switch On Disabled/Ready (!enable); quick stop
// requested keeps/puts an enabled drive in Quick Stop Active. A drive in Fault gets 0 (the fault
// reset edge is the caller's: see CanopenArm).
std::uint16_t next_controlword(DriveState s, bool enable, bool quick_stop);

// --- faults the canopen HAL reports in ArmState::fault_code ---
enum class FaultKind : std::uint8_t {
  kNone = 0,
  kHeartbeat = 1,      // no heartbeat within the consumer time
  kNodeState = 2,      // node left Operational (boot-up, pre-operational, stopped)
  kEmcy = 3,           // emergency message with a non-zero error code
  kDriveFault = 4,     // statusword Fault; detail = 0x603F error code
  kTpdoMissing = 5,    // TPDOs missing for tpdo_miss_limit consecutive cycles
  kBusOff = 6,         // the CAN controller went bus-off
  kEnableTimeout = 7,  // drive did not reach Operation Enabled in time
  kTransport = 8,      // the transport refused frames repeatedly / was closed
};
const char* to_string(FaultKind k);
inline constexpr std::uint32_t make_fault_code(FaultKind k, int node, std::uint16_t detail) {
  return (static_cast<std::uint32_t>(k) << 24) | ((static_cast<std::uint32_t>(node) & 0xFF) << 16) |
         detail;
}
inline constexpr FaultKind fault_kind(std::uint32_t code) {
  return static_cast<FaultKind>(code >> 24);
}
inline constexpr int fault_node(std::uint32_t code) {
  return static_cast<int>((code >> 16) & 0xFF);
}
inline constexpr std::uint16_t fault_detail(std::uint32_t code) {
  return static_cast<std::uint16_t>(code & 0xFFFF);
}
// "heartbeat of node 3 missing (consumer time 200 ms)" etc.; EMCY details given separately.
std::string describe_fault_code(std::uint32_t code);
// Text of a CiA 301 emergency error code class ("current", "voltage", "temperature", ...).
const char* describe_emcy_class(std::uint16_t error_code);

// One line with the CANopen meaning of a frame, like candump with a dictionary:
// "0x703  [1] 05                       heartbeat node 3: operational".
std::string describe_frame(const CanFrame& f);

// Little-endian packing.
inline std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

}  // namespace sai::hal::socketcan
