#include "hal/socketcan/canopen_arm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "hal/socketcan/emulator/drive_emulator.hpp"
#include "hal/socketcan/sdo_client.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::hal::socketcan {
namespace {

constexpr std::uint16_t kSlotState = 1;
constexpr std::uint16_t kSlotVelocity = 2;
constexpr std::uint16_t kSlotEmcy = 3;
constexpr std::uint16_t kSlotHeartbeat = 4;
constexpr std::uint16_t kSlotSdo = 5;
constexpr int kTransportErrorLimit = 50;

}  // namespace

CanopenArm::CanopenArm(std::unique_ptr<CanTransport> transport, const CanopenConfig& config,
                       const CanopenArmConfig& arm_config, const robot::ArmModel& model,
                       Clock clock)
    : transport_(std::move(transport)),
      config_(config),
      arm_config_(arm_config),
      model_(model),
      clock_(clock ? std::move(clock) : Clock(realtime::monotonic_ns)),
      dof_(std::min<int>(static_cast<int>(arm_config.joints.size()), kMaxJoints)) {
  for (int j = 0; j < dof_; ++j) {
    auto& d = drives_[static_cast<std::size_t>(j)];
    const auto& jc = arm_config.joints[static_cast<std::size_t>(j)];
    d.node = jc.node;
    d.units = jc.units;
    d.rated_torque_nm = jc.rated_torque_nm;
    const auto slot = static_cast<std::uint16_t>(j + 1);
    cob_slot_[tpdo_cob(config.tpdo_state, d.node)] =
        static_cast<std::uint16_t>((kSlotState << 8) | slot);
    cob_slot_[tpdo_cob(config.tpdo_velocity, d.node)] =
        static_cast<std::uint16_t>((kSlotVelocity << 8) | slot);
    cob_slot_[kCobEmcy + static_cast<std::uint32_t>(d.node)] =
        static_cast<std::uint16_t>((kSlotEmcy << 8) | slot);
    cob_slot_[kCobHeartbeat + static_cast<std::uint32_t>(d.node)] =
        static_cast<std::uint16_t>((kSlotHeartbeat << 8) | slot);
    cob_slot_[kCobSdoTx + static_cast<std::uint32_t>(d.node)] =
        static_cast<std::uint16_t>((kSlotSdo << 8) | slot);
  }
}

CanopenArm::~CanopenArm() {
  // Leave the drives with their power stage off and the nodes pre-operational.
  if (brought_up_ && transport_) {
    enable_requested_ = false;
    target_.fill(0);
    send_cycle(true);
    (void)transport_->send(nmt_frame(NmtCommand::kPreOperational, 0));
  }
  emulator_.reset();  // stops the emulator thread before the transport closes
}

void CanopenArm::attach_emulator(std::unique_ptr<DriveEmulator> emulator) {
  emulator_ = std::move(emulator);
}

void CanopenArm::latch(FaultKind kind, int node, std::uint16_t detail) noexcept {
  std::uint32_t expected = 0;
  fault_code_.compare_exchange_strong(expected, make_fault_code(kind, node, detail),
                                      std::memory_order_acq_rel);
}

void CanopenArm::dispatch(const CanFrame& f, std::int64_t now) noexcept {
  const std::uint32_t id = cob_id(f);
  const std::uint16_t slot = cob_slot_[id];
  if (slot == 0) return;  // not one of our nodes' (another master's traffic, our own echoes)
  const int j = (slot & 0xFF) - 1;
  auto& d = drives_[static_cast<std::size_t>(j)];
  switch (slot >> 8) {
    case kSlotState:
      if (f.can_dlc != 8) {
        bad_frames_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      d.statusword.store(get_u16(f.data), std::memory_order_relaxed);
      d.position = static_cast<std::int32_t>(get_u32(f.data + 2));
      d.torque = static_cast<std::int16_t>(get_u16(f.data + 6));
      d.got_state = true;
      tpdos_.fetch_add(1, std::memory_order_relaxed);
      break;
    case kSlotVelocity:
      if (f.can_dlc != 6) {
        bad_frames_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      d.velocity = static_cast<std::int32_t>(get_u32(f.data));
      d.error_code = get_u16(f.data + 4);
      d.got_velocity = true;
      tpdos_.fetch_add(1, std::memory_order_relaxed);
      break;
    case kSlotEmcy: {
      if (f.can_dlc < 3) {
        bad_frames_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      std::uint64_t raw = 0;
      for (int i = 0; i < 8; ++i)
        raw |= static_cast<std::uint64_t>(i < f.can_dlc ? f.data[i] : 0) << (8 * i);
      d.last_emcy.store(raw, std::memory_order_relaxed);
      emcys_.fetch_add(1, std::memory_order_relaxed);
      const std::uint16_t code = get_u16(f.data);
      if (code != 0) latch(FaultKind::kEmcy, d.node, code);
      break;
    }
    case kSlotHeartbeat: {
      if (f.can_dlc < 1) return;
      const auto st = static_cast<NmtState>(f.data[0] & 0x7F);
      heartbeats_.fetch_add(1, std::memory_order_relaxed);
      d.last_heartbeat_ns = now;
      d.nmt = st;
      if (st == NmtState::kBootUp) d.booted = true;
      if (brought_up_ && st != NmtState::kOperational) {
        latch(FaultKind::kNodeState, d.node, static_cast<std::uint16_t>(st));
      }
      break;
    }
    default:
      break;  // late SDO answers: ignored
  }
}

void CanopenArm::send_cycle(bool with_sync) noexcept {
  std::array<CanFrame, kMaxJoints + 1> frames{};
  int n = 0;
  for (int j = 0; j < dof_; ++j) {
    auto& d = drives_[static_cast<std::size_t>(j)];
    const DriveState ds = decode_statusword(d.statusword.load(std::memory_order_relaxed));
    std::uint16_t cw;
    if (d.reset_phase == 2) {
      cw = kCwDisableVoltage;
      d.reset_phase = 1;
    } else if (d.reset_phase == 1) {
      cw = kCwFaultReset;  // rising edge of bit 7
      d.reset_phase = 0;
    } else {
      cw = next_controlword(ds, enable_requested_, quick_stop_);
    }
    d.controlword.store(cw, std::memory_order_relaxed);
    const bool moving = ds == DriveState::kOperationEnabled && !quick_stop_ && enable_requested_;
    std::int32_t target = 0;
    if (config_.mode == kModeCsp) {
      if (!moving || !d.csp_tracking) {
        d.csp_target = static_cast<double>(d.position);
        d.csp_tracking = moving;
      } else {
        d.csp_target += static_cast<double>(target_[static_cast<std::size_t>(j)]) * period_s_;
      }
      target = static_cast<std::int32_t>(std::lround(d.csp_target));
    } else {
      target = moving ? target_[static_cast<std::size_t>(j)] : 0;
    }
    CanFrame& f = frames[static_cast<std::size_t>(n++)];
    f.can_id = rpdo_cob(config_.rpdo, d.node);
    f.can_dlc = 6;
    put_u16(f.data, cw);
    put_u32(f.data + 2, static_cast<std::uint32_t>(target));
  }
  if (with_sync) {
    CanFrame& s = frames[static_cast<std::size_t>(n++)];
    s.can_id = kCobSync;
    s.can_dlc = 0;
  }
  // One sendmmsg for the RPDOs and the SYNC (the SYNC last, after every drive's RPDO).
  const int sent = transport_->send_batch(frames.data(), n);
  rpdos_.fetch_add(static_cast<std::uint64_t>(dof_), std::memory_order_relaxed);
  if (with_sync) {
    syncs_.fetch_add(1, std::memory_order_relaxed);
    sync_pending_ = true;
    sync_sent_this_cycle_ = true;
  }
  if (sent == n) {
    tx_errors_in_row_ = 0;
    return;
  }
  if (sent < 0) {
    tx_errors_.fetch_add(1, std::memory_order_relaxed);
  } else {
    tx_dropped_.fetch_add(static_cast<std::uint64_t>(n - sent), std::memory_order_relaxed);
  }
  if (++tx_errors_in_row_ >= kTransportErrorLimit) {
    latch(FaultKind::kTransport, 0,
          static_cast<std::uint16_t>(std::min(tx_errors_in_row_, 0xFFFF)));
  }
}

HalStatus CanopenArm::read(ArmState& out) noexcept {
  const std::int64_t now = clock_();
  cycles_.fetch_add(1, std::memory_order_relaxed);
  if (last_cycle_ns_ != 0) {
    period_s_ = std::clamp(static_cast<double>(now - last_cycle_ns_) * 1e-9, 1e-5, 0.05);
  }
  last_cycle_ns_ = now;
  sync_sent_this_cycle_ = false;

  // 1. Drain everything that arrived since the last cycle.
  while (true) {
    const int n = transport_->receive_batch(rx_.data(), static_cast<int>(rx_.size()));
    if (n < 0) {
      if (++rx_errors_in_row_ >= kTransportErrorLimit) latch(FaultKind::kTransport, 0, 0);
      break;
    }
    rx_errors_in_row_ = 0;
    for (int i = 0; i < n; ++i) {
      if (!is_error_frame(rx_[static_cast<std::size_t>(i)]))
        dispatch(rx_[static_cast<std::size_t>(i)], now);
    }
    if (n < static_cast<int>(rx_.size())) break;  // drained
  }
  if (transport_->bus_state() == BusState::kBusOff) latch(FaultKind::kBusOff, 0, 0);

  // 2. TPDOs answering the last SYNC.
  bool fresh = false;
  if (sync_pending_) {
    sync_pending_ = false;
    for (int j = 0; j < dof_; ++j) {
      auto& d = drives_[static_cast<std::size_t>(j)];
      if (d.got_state && d.got_velocity) {
        d.missed = 0;
        d.have_sample = true;
        fresh = true;
      } else {
        tpdo_missed_.fetch_add(1, std::memory_order_relaxed);
        if (++d.missed >= config_.tpdo_miss_limit && brought_up_) {
          latch(FaultKind::kTpdoMissing, d.node,
                static_cast<std::uint16_t>(std::min(d.missed, 0xFFFF)));
        }
      }
      d.got_state = false;
      d.got_velocity = false;
    }
  }

  // 3. Heartbeat consumer, drive faults, enable progress.
  bool all_enabled = dof_ > 0;
  const std::int64_t hb_timeout = std::int64_t{config_.heartbeat_timeout_ms} * 1'000'000;
  for (int j = 0; j < dof_; ++j) {
    auto& d = drives_[static_cast<std::size_t>(j)];
    if (brought_up_ && now - d.last_heartbeat_ns > hb_timeout) {
      latch(FaultKind::kHeartbeat, d.node,
            static_cast<std::uint16_t>(config_.heartbeat_timeout_ms));
    }
    const DriveState ds = decode_statusword(d.statusword.load(std::memory_order_relaxed));
    if ((ds == DriveState::kFault || ds == DriveState::kFaultReactionActive) && d.have_sample &&
        now >= reset_grace_until_ns_) {
      latch(FaultKind::kDriveFault, d.node, d.error_code);
    }
    if (ds != DriveState::kOperationEnabled) all_enabled = false;
  }
  all_enabled_.store(all_enabled, std::memory_order_relaxed);
  if (enable_requested_ && !all_enabled && !quick_stop_ &&
      now - enable_since_ns_ > std::int64_t{config_.enable_timeout_ms} * 1'000'000) {
    for (int j = 0; j < dof_; ++j) {
      auto& d = drives_[static_cast<std::size_t>(j)];
      const DriveState ds = decode_statusword(d.statusword.load(std::memory_order_relaxed));
      if (ds != DriveState::kOperationEnabled) {
        latch(FaultKind::kEnableTimeout, d.node, static_cast<std::uint16_t>(ds));
        break;
      }
    }
  }

  // 4. The sample.
  if (fresh) stamp_ns_ = now;
  out.dof = dof_;
  for (int j = 0; j < dof_; ++j) {
    const auto& d = drives_[static_cast<std::size_t>(j)];
    out.position[static_cast<std::size_t>(j)] = d.units.from_counts(d.position);
    out.velocity[static_cast<std::size_t>(j)] = d.units.from_counts_per_s(d.velocity);
    out.effort[static_cast<std::size_t>(j)] =
        d.units.direction * static_cast<double>(d.torque) * 1e-3 * d.rated_torque_nm;
  }
  const std::uint32_t fault = fault_code_.load(std::memory_order_acquire);
  out.fault_code = fault;
  out.state = fault != 0 ? DeviceState::kFault
                         : (all_enabled ? DeviceState::kEnabled : DeviceState::kDisabled);
  out.stamp_ns = stamp_ns_;

  // 5. A cycle without a write (arm disabled): keep the drives sampled.
  if (cycle_open_ && brought_up_) send_cycle(true);
  cycle_open_ = true;

  if (fault != 0) return HalStatus::kFault;
  return fresh ? HalStatus::kOk : HalStatus::kStale;
}

HalStatus CanopenArm::write(const JointVelocityCommand& cmd) noexcept {
  for (int j = 0; j < dof_; ++j) {
    const double v = cmd.velocity[static_cast<std::size_t>(j)];
    target_[static_cast<std::size_t>(j)] =
        std::isfinite(v) ? drives_[static_cast<std::size_t>(j)].units.to_counts_per_s(v) : 0;
  }
  cycle_open_ = false;
  if (!brought_up_) return HalStatus::kIoError;
  send_cycle(!sync_sent_this_cycle_);
  return HalStatus::kOk;
}

HalStatus CanopenArm::enable() noexcept {
  if (!brought_up_) return HalStatus::kIoError;
  const std::int64_t now = clock_();
  if (fault_code_.load(std::memory_order_acquire) != 0) {
    // Reset: clear the latch, send the drives in Fault their fault-reset edge and give them
    // fault_reset_grace_ms to leave Fault; a cause that persists latches again.
    for (int j = 0; j < dof_; ++j) {
      auto& d = drives_[static_cast<std::size_t>(j)];
      const DriveState ds = decode_statusword(d.statusword.load(std::memory_order_relaxed));
      if (ds == DriveState::kFault || ds == DriveState::kFaultReactionActive) d.reset_phase = 2;
      d.missed = 0;
    }
    reset_grace_until_ns_ = now + std::int64_t{config_.fault_reset_grace_ms} * 1'000'000;
    tx_errors_in_row_ = 0;
    rx_errors_in_row_ = 0;
    fault_code_.store(0, std::memory_order_release);
  }
  enable_requested_ = true;
  enable_since_ns_ = now;
  target_.fill(0);
  return HalStatus::kOk;
}

HalStatus CanopenArm::disable() noexcept {
  enable_requested_ = false;
  target_.fill(0);
  return HalStatus::kOk;
}

void CanopenArm::request_stop(StopRequest r) noexcept {
  switch (config_.quick_stop) {
    case QuickStopOn::kEstop:
      quick_stop_ = r == StopRequest::kEstop;
      break;
    case QuickStopOn::kHold:
      quick_stop_ = r != StopRequest::kNone;
      break;
    case QuickStopOn::kNever:
      quick_stop_ = false;
      break;
  }
  if (!quick_stop_) enable_since_ns_ = clock_();  // leaving quick stop restarts the enable timer
}

std::string CanopenArm::describe_fault(std::uint32_t code) const {
  std::string s = describe_fault_code(code);
  const FaultKind k = fault_kind(code);
  if (k == FaultKind::kEmcy || k == FaultKind::kDriveFault) {
    for (int j = 0; j < dof_; ++j) {
      const auto& d = drives_[static_cast<std::size_t>(j)];
      if (d.node != fault_node(code)) continue;
      const std::uint64_t e = d.last_emcy.load(std::memory_order_relaxed);
      if (e == 0) break;
      char buf[160];
      std::snprintf(
          buf, sizeof(buf),
          "; last EMCY: code 0x%04X, error register 0x%02X, manufacturer bytes "
          "%02X %02X %02X %02X %02X",
          static_cast<unsigned>(e & 0xFFFF), static_cast<unsigned>((e >> 16) & 0xFF),
          static_cast<unsigned>((e >> 24) & 0xFF), static_cast<unsigned>((e >> 32) & 0xFF),
          static_cast<unsigned>((e >> 40) & 0xFF), static_cast<unsigned>((e >> 48) & 0xFF),
          static_cast<unsigned>((e >> 56) & 0xFF));
      s += buf;
    }
  }
  if (fault_node(code) != 0) {
    for (int j = 0; j < dof_; ++j) {
      if (drives_[static_cast<std::size_t>(j)].node == fault_node(code)) {
        s += " (joint " + std::to_string(j + 1) + ")";
      }
    }
  }
  return s;
}

CanopenStats CanopenArm::stats() const {
  CanopenStats s;
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.syncs = syncs_.load(std::memory_order_relaxed);
  s.rpdos = rpdos_.load(std::memory_order_relaxed);
  s.tpdos = tpdos_.load(std::memory_order_relaxed);
  s.tpdo_missed = tpdo_missed_.load(std::memory_order_relaxed);
  s.bad_frames = bad_frames_.load(std::memory_order_relaxed);
  s.emcys = emcys_.load(std::memory_order_relaxed);
  s.heartbeats = heartbeats_.load(std::memory_order_relaxed);
  s.tx_dropped = tx_dropped_.load(std::memory_order_relaxed);
  s.tx_errors = tx_errors_.load(std::memory_order_relaxed);
  s.fault_code = fault_code_.load(std::memory_order_acquire);
  s.bus = transport_->bus_state();
  s.all_enabled = all_enabled_.load(std::memory_order_relaxed);
  return s;
}

DriveState CanopenArm::drive_state(int joint) const {
  return decode_statusword(
      drives_[static_cast<std::size_t>(joint)].statusword.load(std::memory_order_relaxed));
}

std::uint16_t CanopenArm::controlword(int joint) const {
  return drives_[static_cast<std::size_t>(joint)].controlword.load(std::memory_order_relaxed);
}

// --- bring-up (non-RT) ---

Result<void> CanopenArm::configure(int j) {
  const auto& d = drives_[static_cast<std::size_t>(j)];
  const int node = d.node;
  SdoClient sdo(*transport_, config_.sdo_timeout_ms,
                [this](const CanFrame& f) { dispatch(f, clock_()); });
  auto type = sdo.read_u32(node, 0x1000, 0);
  if (!type) return std::unexpected(type.error());
  if ((*type & 0xFFFF) != 402) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "device type 0x%08X is not a CiA 402 drive profile (402)",
                  *type);
    return make_error(ErrorCode::kUnsupported, "node " + std::to_string(node) + ": " + buf);
  }
  struct W {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t value;
    int size;
  };
  std::vector<W> w;
  w.push_back({0x1017, 0, static_cast<std::uint32_t>(config_.heartbeat_ms), 2});
  auto pdo = [&](std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                 std::initializer_list<std::uint32_t> entries) {
    w.push_back({comm, 1, 0x80000000u | cob, 4});  // invalid while mapping
    w.push_back({map, 0, 0, 1});
    std::uint8_t k = 1;
    for (std::uint32_t e : entries) w.push_back({map, k++, e, 4});
    w.push_back({map, 0, static_cast<std::uint32_t>(entries.size()), 1});
    w.push_back({comm, 2, 1, 1});  // synchronous, every SYNC
    w.push_back({comm, 1, cob, 4});
  };
  const auto rp = static_cast<std::uint16_t>(config_.rpdo - 1);
  const auto ts = static_cast<std::uint16_t>(config_.tpdo_state - 1);
  const auto tv = static_cast<std::uint16_t>(config_.tpdo_velocity - 1);
  pdo(static_cast<std::uint16_t>(0x1400 + rp), static_cast<std::uint16_t>(0x1600 + rp),
      rpdo_cob(config_.rpdo, node),
      {0x60400010u, config_.mode == kModeCsp ? 0x607A0020u : 0x60FF0020u});
  pdo(static_cast<std::uint16_t>(0x1800 + ts), static_cast<std::uint16_t>(0x1A00 + ts),
      tpdo_cob(config_.tpdo_state, node), {0x60410010u, 0x60640020u, 0x60770010u});
  pdo(static_cast<std::uint16_t>(0x1800 + tv), static_cast<std::uint16_t>(0x1A00 + tv),
      tpdo_cob(config_.tpdo_velocity, node), {0x606C0020u, 0x603F0010u});
  w.push_back({kObjModes, 0, static_cast<std::uint8_t>(config_.mode), 1});
  w.push_back({kObjEncoderResolution, 1, static_cast<std::uint32_t>(d.units.counts_per_rev), 4});
  w.push_back({kObjEncoderResolution, 2, 1, 4});
  w.push_back(
      {kObjGearRatio, 1, static_cast<std::uint32_t>(std::lround(d.units.gear_ratio * 1000.0)), 4});
  w.push_back({kObjGearRatio, 2, 1000, 4});
  const auto& lim = model_.limits[static_cast<std::size_t>(j)];
  const double cpr = d.units.counts_per_rad();
  w.push_back({kObjMaxProfileVelocity, 0,
               static_cast<std::uint32_t>(std::min(4.0e9, std::ceil(lim.vel_max * cpr * 1.05))),
               4});
  w.push_back(
      {kObjQuickStopDecel, 0,
       static_cast<std::uint32_t>(std::min(4.0e9, std::ceil(config_.quick_stop_decel * cpr))), 4});
  if (!lim.continuous) {
    const std::int32_t a = d.units.to_counts(lim.pos_min - 0.01);
    const std::int32_t b = d.units.to_counts(lim.pos_max + 0.01);
    w.push_back({kObjSoftwareLimits, 1, static_cast<std::uint32_t>(std::min(a, b)), 4});
    w.push_back({kObjSoftwareLimits, 2, static_cast<std::uint32_t>(std::max(a, b)), 4});
  }
  for (const auto& x : w) {
    if (auto r = sdo.write_verify(node, x.index, x.sub, x.value, x.size); !r) {
      return std::unexpected(r.error());
    }
  }
  return {};
}

Result<void> CanopenArm::bring_up() {
  const std::string who = "canopen arm '" + model_.name + "' on '" + transport_->name() + "'";
  SdoClient bus(*transport_, config_.sdo_timeout_ms,
                [this](const CanFrame& f) { dispatch(f, clock_()); });
  std::set<int> nodes;
  for (int j = 0; j < dof_; ++j) nodes.insert(drives_[static_cast<std::size_t>(j)].node);

  // 1. NMT reset and boot-up.
  if (config_.reset != BringUpReset::kNone) {
    for (int j = 0; j < dof_; ++j) drives_[static_cast<std::size_t>(j)].booted = false;
    for (int n : nodes) {
      auto r = bus.nmt(config_.reset == BringUpReset::kNode ? NmtCommand::kResetNode
                                                            : NmtCommand::kResetCommunication,
                       n);
      if (!r) return make_error(r.error().code, who + ": " + r.error().message);
    }
    auto all_booted = [&] {
      for (int j = 0; j < dof_; ++j) {
        if (!drives_[static_cast<std::size_t>(j)].booted) return false;
      }
      return true;
    };
    bus.wait_for(
        [&](const CanFrame& f) {
          dispatch(f, clock_());
          return all_booted();
        },
        config_.boot_timeout_ms);
    if (!all_booted()) {
      std::string missing;
      for (int j = 0; j < dof_; ++j) {
        const auto& d = drives_[static_cast<std::size_t>(j)];
        if (!d.booted) missing += (missing.empty() ? "" : ", ") + std::to_string(d.node);
      }
      return make_error(ErrorCode::kTimeout,
                        who + ": no boot-up message (0x700 + node) from node(s) " + missing +
                            " within " + std::to_string(config_.boot_timeout_ms) +
                            " ms after the NMT reset; check power, wiring, node ids and bitrate");
    }
  }

  // 2. SDO configuration of every drive, each value read back.
  for (int j = 0; j < dof_; ++j) {
    if (auto r = configure(j); !r) {
      return make_error(r.error().code,
                        who + ", joint " + std::to_string(j + 1) + ": " + r.error().message);
    }
  }

  // 3. NMT start; wait for every node's heartbeat in Operational.
  for (int n : nodes) {
    if (auto r = bus.nmt(NmtCommand::kStart, n); !r) {
      return make_error(r.error().code, who + ": " + r.error().message);
    }
  }
  auto all_operational = [&] {
    for (int j = 0; j < dof_; ++j) {
      if (drives_[static_cast<std::size_t>(j)].nmt != NmtState::kOperational) return false;
    }
    return true;
  };
  for (int j = 0; j < dof_; ++j) drives_[static_cast<std::size_t>(j)].nmt = NmtState::kUnknown;
  bus.wait_for(
      [&](const CanFrame& f) {
        dispatch(f, clock_());
        return all_operational();
      },
      config_.boot_timeout_ms + 2 * config_.heartbeat_timeout_ms);
  if (!all_operational()) {
    std::string missing;
    for (int j = 0; j < dof_; ++j) {
      const auto& d = drives_[static_cast<std::size_t>(j)];
      if (d.nmt != NmtState::kOperational) {
        missing +=
            (missing.empty() ? "" : ", ") + std::to_string(d.node) + " (" + to_string(d.nmt) + ")";
      }
    }
    return make_error(ErrorCode::kTimeout, who + ": node(s) " + missing +
                                               " did not report Operational in a heartbeat after "
                                               "NMT start");
  }
  const std::int64_t now = clock_();
  for (int j = 0; j < dof_; ++j) drives_[static_cast<std::size_t>(j)].last_heartbeat_ns = now;
  fault_code_.store(0, std::memory_order_release);
  brought_up_ = true;
  cycle_open_ = true;
  return {};
}

}  // namespace sai::hal::socketcan
