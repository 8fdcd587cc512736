// CanopenArm: hal::Arm on CiA 402 drives, one per joint, over a CanTransport (the CANopen master
// of one bus; CiA 301 subset). Two phases:
//  * bring_up() (start-up, blocking, non-RT): NMT reset and boot-up detection, SDO configuration
//    of every drive from the config (heartbeat producer 0x1017, RPDO/TPDO communication and
//    mapping 0x1400/0x1600/0x1800/0x1A00, mode 0x6060, encoder resolution 0x608F, gear 0x6091,
//    velocity limit 0x607F, quick-stop deceleration 0x6085, software limits 0x607D), each value
//    read back and compared, then NMT start and the first heartbeats in Operational.
//  * the servo cycle (RT: no allocation, no locks, no blocking): read() drains the socket and
//    decodes TPDOs (statusword, position, torque / velocity, 0x603F error code), EMCYs and
//    heartbeats; write() sends one RPDO per drive (controlword + target velocity or position)
//    and the SYNC (one sendmmsg; the drain uses recvmmsg). If a cycle had no write (arm disabled),
//    the next read() sends them, so the drives are sampled every cycle. The 402 state machine
//    follows enable()/disable() and request_stop() (quick stop as configured); the first fault is
//    latched with a fault code (canopen.hpp: kind, node, detail) until a reset (disable() +
//    enable(), which also sends the drives' fault-reset edge): heartbeat timeout, node leaving
//    Operational, EMCY, drive fault, TPDOs missing tpdo_miss_limit cycles in a row, bus-off, enable
//    timeout, transport errors.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>

#include "hal/arm.hpp"
#include "hal/socketcan/can_transport.hpp"
#include "hal/socketcan/canopen.hpp"
#include "hal/socketcan/canopen_config.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::hal::socketcan {

class DriveEmulator;

struct CanopenStats {
  std::uint64_t cycles = 0;
  std::uint64_t syncs = 0;
  std::uint64_t rpdos = 0;
  std::uint64_t tpdos = 0;
  std::uint64_t tpdo_missed = 0;  // (node, cycle) pairs without both TPDOs
  std::uint64_t bad_frames = 0;   // PDOs of the wrong length, unknown COB-IDs of our nodes
  std::uint64_t emcys = 0;
  std::uint64_t heartbeats = 0;
  std::uint64_t tx_dropped = 0;  // TX queue full
  std::uint64_t tx_errors = 0;
  std::uint32_t fault_code = 0;
  BusState bus = BusState::kActive;
  bool all_enabled = false;
};

class CanopenArm : public Arm {
 public:
  using Clock = std::function<std::int64_t()>;
  // `model` must outlive the arm (the configs are copied).
  CanopenArm(std::unique_ptr<CanTransport> transport, const CanopenConfig& config,
             const CanopenArmConfig& arm_config, const robot::ArmModel& model, Clock clock = {});
  ~CanopenArm() override;

  // Start-up (non-RT); an error names the joint, node, object and cause.
  Result<void> bring_up();

  int dof() const override { return dof_; }
  HalStatus read(ArmState& out) noexcept override;
  HalStatus write(const JointVelocityCommand& cmd) noexcept override;
  HalStatus enable() noexcept override;
  HalStatus disable() noexcept override;
  void request_stop(StopRequest request) noexcept override;
  std::string describe_fault(std::uint32_t code) const override;

  // Any thread.
  CanopenStats stats() const;
  DriveState drive_state(int joint) const;
  std::uint16_t controlword(int joint) const;
  const CanTransport& transport() const { return *transport_; }
  const CanopenConfig& config() const { return config_; }
  const CanopenArmConfig& arm_config() const { return arm_config_; }

  // The emulated drives on the far end of the transport (interface: emulator), owned by the arm
  // so that they live exactly as long as it does.
  void attach_emulator(std::unique_ptr<DriveEmulator> emulator);
  DriveEmulator* emulator() const { return emulator_.get(); }

 private:
  struct Drive {
    int node = 0;
    JointUnits units;
    double rated_torque_nm = 1.0;
    std::atomic<std::uint16_t> statusword{0};
    std::atomic<std::uint16_t> controlword{0};
    std::int32_t position = 0;
    std::int32_t velocity = 0;
    std::int16_t torque = 0;
    std::uint16_t error_code = 0;
    bool got_state = false;
    bool got_velocity = false;
    bool have_sample = false;
    int missed = 0;
    std::int64_t last_heartbeat_ns = 0;
    NmtState nmt = NmtState::kUnknown;
    bool booted = false;
    int reset_phase = 0;      // fault-reset edge: 2 = send 0, 1 = send 0x80
    double csp_target = 0.0;  // CSP: integrated target position (counts)
    bool csp_tracking = false;
    std::atomic<std::uint64_t> last_emcy{0};  // the 8 data bytes of the last EMCY
  };

  void dispatch(const CanFrame& f, std::int64_t now) noexcept;
  void latch(FaultKind kind, int node, std::uint16_t detail) noexcept;
  void send_cycle(bool with_sync) noexcept;
  Result<void> configure(int joint);

  std::unique_ptr<CanTransport> transport_;
  CanopenConfig config_;
  CanopenArmConfig arm_config_;
  const robot::ArmModel& model_;
  Clock clock_;
  int dof_;
  double period_s_ = 0.001;
  std::array<Drive, kMaxJoints> drives_;
  std::array<std::uint16_t, 0x800> cob_slot_{};    // COB-ID -> (kind << 8) | (joint + 1)
  std::array<std::int32_t, kMaxJoints> target_{};  // counts/s
  std::array<CanFrame, CanTransport::kMaxBatch> rx_{};
  std::unique_ptr<DriveEmulator> emulator_;

  bool brought_up_ = false;
  bool enable_requested_ = false;
  std::int64_t enable_since_ns_ = 0;
  std::int64_t reset_grace_until_ns_ = 0;
  bool quick_stop_ = false;
  bool sync_pending_ = false;
  bool cycle_open_ = true;
  bool sync_sent_this_cycle_ = false;
  std::int64_t last_cycle_ns_ = 0;
  std::int64_t stamp_ns_ = 0;
  int tx_errors_in_row_ = 0;
  int rx_errors_in_row_ = 0;
  std::atomic<std::uint32_t> fault_code_{0};
  std::atomic<bool> all_enabled_{false};

  std::atomic<std::uint64_t> cycles_{0}, syncs_{0}, rpdos_{0}, tpdos_{0}, tpdo_missed_{0},
      bad_frames_{0}, emcys_{0}, heartbeats_{0}, tx_dropped_{0}, tx_errors_{0};
};

}  // namespace sai::hal::socketcan
