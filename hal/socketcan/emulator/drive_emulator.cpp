#include "hal/socketcan/emulator/drive_emulator.hpp"

#include <linux/can/error.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>

#include "shared/realtime/clock.hpp"

namespace sai::hal::socketcan {

DriveEmulator::DriveEmulator(std::unique_ptr<CanTransport> transport,
                             std::vector<EmulatedDriveParams> drives)
    : t_(std::move(transport)) {
  drives_.resize(drives.size());
  for (std::size_t i = 0; i < drives.size(); ++i) {
    drives_[i].params = drives[i];
    drives_[i].pos = drives[i].initial_position;
    init_od(drives_[i]);
  }
}

DriveEmulator::~DriveEmulator() { stop(); }

void DriveEmulator::init_od(Drive& d) {
  auto entry = [&](bool writable, std::uint16_t i, std::uint8_t s, std::uint8_t size,
                   std::uint32_t v, bool map) {
    Entry e;
    e.size = size;
    e.writable = writable;
    e.mappable = map;
    e.value = e.initial = v;
    d.od[key(i, s)] = e;
  };
  auto ro = [&](std::uint16_t i, std::uint8_t s, std::uint8_t size, std::uint32_t v,
                bool map = false) { entry(false, i, s, size, v, map); };
  auto rw = [&](std::uint16_t i, std::uint8_t s, std::uint8_t size, std::uint32_t v,
                bool map = false) { entry(true, i, s, size, v, map); };
  auto str = [&](std::uint16_t i, std::uint8_t s, const std::string& v, bool writable) {
    Entry e;
    e.size = 0;
    e.writable = writable;
    e.text = e.initial_text = v;
    d.od[key(i, s)] = e;
  };
  const auto node = static_cast<std::uint32_t>(d.params.node);
  ro(0x1000, 0, 4, 0x00020192);  // CiA 402, servo drive
  ro(0x1001, 0, 1, 0);
  str(0x1008, 0, d.params.name, false);
  rw(0x1017, 0, 2, 0);
  ro(0x1018, 0, 1, 4);
  ro(0x1018, 1, 4, 0x00000A5A);
  ro(0x1018, 2, 4, 0x0000402E);
  ro(0x1018, 3, 4, 0x00010000);
  ro(0x1018, 4, 4, node);
  for (std::uint16_t k = 0; k < 4; ++k) {
    const std::uint32_t valid = k < 2 ? 0 : 0x80000000u;
    ro(static_cast<std::uint16_t>(0x1400 + k), 0, 1, 2);
    rw(static_cast<std::uint16_t>(0x1400 + k), 1, 4, valid | (0x200u + 0x100u * k + node));
    rw(static_cast<std::uint16_t>(0x1400 + k), 2, 1, 255);
    ro(static_cast<std::uint16_t>(0x1800 + k), 0, 1, 2);
    rw(static_cast<std::uint16_t>(0x1800 + k), 1, 4, valid | (0x180u + 0x100u * k + node));
    rw(static_cast<std::uint16_t>(0x1800 + k), 2, 1, 255);
    for (std::uint8_t s = 0; s <= 8; ++s) {
      rw(static_cast<std::uint16_t>(0x1600 + k), s, s == 0 ? 1 : 4, 0);
      rw(static_cast<std::uint16_t>(0x1A00 + k), s, s == 0 ? 1 : 4, 0);
    }
  }
  str(0x2000, 0, "", true);
  ro(kObjErrorCode, 0, 2, 0, true);
  rw(kObjControlword, 0, 2, 0, true);
  ro(kObjStatusword, 0, 2, 0, true);
  rw(kObjModes, 0, 1, 0, true);
  ro(kObjModesDisplay, 0, 1, 0, true);
  ro(kObjPositionActual, 0, 4, 0, true);
  ro(kObjVelocityActual, 0, 4, 0, true);
  ro(kObjTorqueActual, 0, 2, 0, true);
  rw(kObjTargetPosition, 0, 4, 0, true);
  ro(kObjSoftwareLimits, 0, 1, 2);
  rw(kObjSoftwareLimits, 1, 4, 0);
  rw(kObjSoftwareLimits, 2, 4, 0);
  rw(kObjMaxProfileVelocity, 0, 4, 0x7FFFFFFF);
  rw(kObjQuickStopDecel, 0, 4, 1000000);
  ro(kObjEncoderResolution, 0, 1, 2);
  rw(kObjEncoderResolution, 1, 4, 4096);
  rw(kObjEncoderResolution, 2, 4, 1);
  ro(kObjGearRatio, 0, 1, 2);
  rw(kObjGearRatio, 1, 4, 1);
  rw(kObjGearRatio, 2, 4, 1);
  rw(kObjTargetVelocity, 0, 4, 0, true);
}

void DriveEmulator::boot(Drive& d, bool reset_all) {
  for (auto& [k, e] : d.od) {
    const std::uint16_t index = static_cast<std::uint16_t>(k >> 8);
    if (reset_all || (index >= 0x1000 && index < 0x2000)) {
      e.value = e.initial;
      e.text = e.initial_text;
    }
  }
  if (reset_all) {
    d.ds = DriveState::kSwitchOnDisabled;
    d.vel = 0.0;
    d.last_cw = 0;
  }
  d.sdo = Drive::Sdo::kIdle;
  d.rpdo_new.fill(false);
  d.nmt = NmtState::kPreOperational;
  d.last_sync_ns = 0;
  d.last_hb_ns = realtime::monotonic_ns();
  publish(d);
  send(make_frame(kCobHeartbeat + static_cast<std::uint32_t>(d.params.node), {0x00}));
}

DriveEmulator::Drive* DriveEmulator::find(int node) {
  for (auto& d : drives_) {
    if (d.params.node == node) return &d;
  }
  return nullptr;
}
const DriveEmulator::Drive* DriveEmulator::find(int node) const {
  for (const auto& d : drives_) {
    if (d.params.node == node) return &d;
  }
  return nullptr;
}

void DriveEmulator::send(const CanFrame& f) {
  if (bus_off_) return;
  for (int i = 0; i < 100; ++i) {
    if (t_->send(f) != IoResult::kWouldBlock) return;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}

void DriveEmulator::start() {
  {
    std::lock_guard lock(mutex_);
    if (!booted_) {
      for (auto& d : drives_) boot(d, true);
      booted_ = true;
    }
  }
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void DriveEmulator::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void DriveEmulator::run() {
  // Emulated hardware answers whatever the host computes: above the planner (FIFO 80), below the
  // servo thread (FIFO 90) when the process may use SCHED_FIFO; otherwise normal priority.
  sched_param sp{};
  sp.sched_priority = 85;
  (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  pthread_setname_np(pthread_self(), "sai-can-emu");
  while (!stop_.load()) poll_once(1);
}

void DriveEmulator::poll_once(int timeout_ms) {
  {
    std::lock_guard lock(mutex_);
    if (!booted_) {
      for (auto& d : drives_) boot(d, true);
      booted_ = true;
    }
  }
  t_->wait_readable(timeout_ms);
  std::lock_guard lock(mutex_);
  CanFrame f;
  while (true) {
    const IoResult r = t_->receive(f);
    if (r == IoResult::kEmpty) break;
    if (r == IoResult::kError) {  // the master's end closed
      stop_.store(true);
      return;
    }
    if (is_error_frame(f)) continue;
    frames_in_.fetch_add(1);
    handle(f, realtime::monotonic_ns());
  }
  timers(realtime::monotonic_ns());
}

void DriveEmulator::timers(std::int64_t now) {
  for (auto it = delayed_.begin(); it != delayed_.end();) {
    if (it->due_ns <= now) {
      send(it->frame);
      it = delayed_.erase(it);
    } else {
      ++it;
    }
  }
  for (auto& d : drives_) {
    const std::uint32_t period_ms = d.od[key(0x1017, 0)].value;
    if (period_ms == 0 || d.no_heartbeat) continue;
    if (now - d.last_hb_ns >= static_cast<std::int64_t>(period_ms) * 1'000'000) {
      d.last_hb_ns = now;
      send(make_frame(kCobHeartbeat + static_cast<std::uint32_t>(d.params.node),
                      {static_cast<std::uint8_t>(d.nmt)}));
    }
  }
}

void DriveEmulator::handle(const CanFrame& f, std::int64_t now) {
  if (bus_off_) return;
  const std::uint32_t id = cob_id(f);
  if (id == kCobNmt) {
    if (f.can_dlc < 2) return;
    for (auto& d : drives_) {
      if (f.data[1] == 0 || f.data[1] == d.params.node)
        handle_nmt(d, static_cast<NmtCommand>(f.data[0]));
    }
    return;
  }
  if (id == kCobSync) {
    syncs_.fetch_add(1);
    for (auto& d : drives_) handle_sync(d, now);
    return;
  }
  const int node = static_cast<int>(id & 0x7F);
  Drive* d = find(node);
  if (d == nullptr || d->nmt == NmtState::kStopped) return;
  if ((id & 0x780) == kCobSdoRx) {
    if (f.can_dlc == 8) handle_sdo(*d, f);
    return;
  }
  if (d->nmt != NmtState::kOperational) return;
  for (int k = 0; k < 4; ++k) {
    const std::uint32_t cob = d->od[key(static_cast<std::uint16_t>(0x1400 + k), 1)].value;
    if ((cob & 0x80000000u) != 0 || (cob & 0x7FF) != id) continue;
    d->rpdo_data[static_cast<std::size_t>(k)] = {};
    std::copy(f.data, f.data + f.can_dlc, d->rpdo_data[static_cast<std::size_t>(k)].begin());
    d->rpdo_len[static_cast<std::size_t>(k)] = f.can_dlc;
    const std::uint32_t type = d->od[key(static_cast<std::uint16_t>(0x1400 + k), 2)].value;
    if (type >= 254) {
      apply_rpdo(*d, k);
    } else {
      d->rpdo_new[static_cast<std::size_t>(k)] = true;
    }
  }
}

void DriveEmulator::handle_nmt(Drive& d, NmtCommand c) {
  switch (c) {
    case NmtCommand::kStart:
      d.nmt = NmtState::kOperational;
      break;
    case NmtCommand::kStop:
      d.nmt = NmtState::kStopped;
      break;
    case NmtCommand::kPreOperational:
      d.nmt = NmtState::kPreOperational;
      break;
    case NmtCommand::kResetNode:
      boot(d, true);
      break;
    case NmtCommand::kResetCommunication:
      boot(d, false);
      break;
  }
}

void DriveEmulator::apply_rpdo(Drive& d, int k) {
  const auto& data = d.rpdo_data[static_cast<std::size_t>(k)];
  const std::uint32_t n = d.od[key(static_cast<std::uint16_t>(0x1600 + k), 0)].value;
  std::size_t pos = 0;
  for (std::uint32_t s = 1; s <= n; ++s) {
    const std::uint32_t e =
        d.od[key(static_cast<std::uint16_t>(0x1600 + k), static_cast<std::uint8_t>(s))].value;
    const std::size_t bytes = (e & 0xFF) / 8;
    if (pos + bytes > d.rpdo_len[static_cast<std::size_t>(k)]) return;  // short RPDO: ignored
    std::uint32_t v = 0;
    for (std::size_t b = 0; b < bytes; ++b)
      v |= static_cast<std::uint32_t>(data[pos + b]) << (8 * b);
    pos += bytes;
    auto it = d.od.find(e >> 8);
    if (it != d.od.end()) it->second.value = v;
  }
  apply_controlword(d, static_cast<std::uint16_t>(d.od[key(kObjControlword, 0)].value));
}

void DriveEmulator::apply_controlword(Drive& d, std::uint16_t cw) {
  const bool reset_edge = (cw & 0x80) != 0 && (d.last_cw & 0x80) == 0;
  d.last_cw = cw;
  auto& ds = d.ds;
  if (ds == DriveState::kFault || ds == DriveState::kFaultReactionActive) {
    if (reset_edge && ds == DriveState::kFault) {
      ds = DriveState::kSwitchOnDisabled;
      d.od[key(kObjErrorCode, 0)].value = 0;
      d.od[key(0x1001, 0)].value = 0;
      send(make_frame(kCobEmcy + static_cast<std::uint32_t>(d.params.node),
                      {0, 0, 0, 0, 0, 0, 0, 0}));
    }
    publish(d);
    return;
  }
  if ((cw & 0x80) != 0) {
    publish(d);
    return;
  }
  if ((cw & 0x02) == 0) {  // disable voltage
    ds = DriveState::kSwitchOnDisabled;
  } else if ((cw & 0x06) == 0x02) {  // quick stop
    if (ds == DriveState::kOperationEnabled) {
      ds = DriveState::kQuickStopActive;
    } else if (ds != DriveState::kQuickStopActive) {
      ds = DriveState::kSwitchOnDisabled;
    }
  } else if ((cw & 0x07) == 0x06) {  // shutdown
    if (ds == DriveState::kSwitchOnDisabled || ds == DriveState::kSwitchedOn ||
        ds == DriveState::kOperationEnabled || ds == DriveState::kNotReadyToSwitchOn) {
      ds = DriveState::kReadyToSwitchOn;
    } else if (ds == DriveState::kQuickStopActive) {
      ds = DriveState::kSwitchOnDisabled;
    }
  } else if ((cw & 0x0F) == 0x07) {  // switch on / disable operation
    if (ds == DriveState::kReadyToSwitchOn || ds == DriveState::kOperationEnabled) {
      ds = DriveState::kSwitchedOn;
    }
  } else if ((cw & 0x0F) == 0x0F) {  // enable operation
    if (ds == DriveState::kReadyToSwitchOn) {
      ds = DriveState::kSwitchedOn;
    } else if ((ds == DriveState::kSwitchedOn || ds == DriveState::kQuickStopActive) &&
               !d.refuse_enable) {
      ds = DriveState::kOperationEnabled;
    }
  }
  publish(d);
}

void DriveEmulator::publish(Drive& d) {
  std::uint16_t sw = statusword_for(d.ds) | kSwRemote;
  if (d.limit_active) sw |= kSwInternalLimit;
  if (d.ds == DriveState::kOperationEnabled) {
    const auto target = static_cast<std::int32_t>(d.od[key(kObjTargetVelocity, 0)].value);
    if (std::abs(d.vel - target) < 1.0 + 0.01 * std::abs(target)) sw |= kSwTargetReached;
  }
  d.od[key(kObjStatusword, 0)].value = sw;
  d.od[key(kObjPositionActual, 0)].value =
      static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(d.pos)));
  d.od[key(kObjVelocityActual, 0)].value =
      static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(d.vel)));
  d.od[key(kObjTorqueActual, 0)].value =
      static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(d.torque)));
  d.od[key(kObjModesDisplay, 0)].value = d.od[key(kObjModes, 0)].value;
}

void DriveEmulator::handle_sync(Drive& d, std::int64_t now) {
  if (d.nmt != NmtState::kOperational) return;
  ++d.sync_count;
  for (int k = 0; k < 4; ++k) {
    if (d.rpdo_new[static_cast<std::size_t>(k)]) {
      d.rpdo_new[static_cast<std::size_t>(k)] = false;
      apply_rpdo(d, k);
    }
  }
  const double dt =
      d.last_sync_ns == 0 ? 0.0 : std::clamp((now - d.last_sync_ns) * 1e-9, 0.0, 0.05);
  d.last_sync_ns = now;
  const double vmax = static_cast<double>(d.od[key(kObjMaxProfileVelocity, 0)].value);
  const auto mode = static_cast<std::int8_t>(d.od[key(kObjModes, 0)].value);
  const double v_old = d.vel;
  double v_target = 0.0;
  if (d.ds == DriveState::kOperationEnabled && mode == kModeCsv) {
    v_target = std::clamp(
        static_cast<double>(static_cast<std::int32_t>(d.od[key(kObjTargetVelocity, 0)].value)),
        -vmax, vmax);
    d.vel += (v_target - d.vel) * (1.0 - std::exp(-dt / d.params.motor_tau_s));
    d.pos += d.vel * dt;
  } else if (d.ds == DriveState::kOperationEnabled && mode == kModeCsp) {
    const double target = static_cast<std::int32_t>(d.od[key(kObjTargetPosition, 0)].value);
    const double step = std::clamp(target - d.pos, -vmax * dt, vmax * dt);
    d.vel = dt > 0.0 ? step / dt : 0.0;
    v_target = d.vel;
    d.pos += step;
  } else if (d.ds == DriveState::kQuickStopActive) {
    const double dec = static_cast<double>(d.od[key(kObjQuickStopDecel, 0)].value) * dt;
    d.vel = d.vel > 0.0 ? std::max(0.0, d.vel - dec) : std::min(0.0, d.vel + dec);
    d.pos += d.vel * dt;
  } else {
    d.vel = 0.0;  // power stage off: the brake holds
  }
  const auto lo = static_cast<std::int32_t>(d.od[key(kObjSoftwareLimits, 1)].value);
  const auto hi = static_cast<std::int32_t>(d.od[key(kObjSoftwareLimits, 2)].value);
  d.limit_active = false;
  if (lo < hi && (d.pos < lo || d.pos > hi)) {
    d.pos = std::clamp(d.pos, static_cast<double>(lo), static_cast<double>(hi));
    d.vel = 0.0;
    d.limit_active = true;
  }
  d.torque =
      vmax > 0.0 ? std::clamp(1000.0 * (v_target - v_old) / vmax * 4.0, -1000.0, 1000.0) : 0.0;
  publish(d);
  send_tpdos(d, now);
}

void DriveEmulator::send_tpdos(Drive& d, std::int64_t now) {
  const bool lose = d.lose != 0;
  if (d.lose > 0) --d.lose;
  const bool corrupt = d.corrupt != 0;
  if (d.corrupt > 0) --d.corrupt;
  const bool delay = d.delay_count != 0;
  if (d.delay_count > 0) --d.delay_count;
  if (lose) return;
  for (int k = 0; k < 4; ++k) {
    const std::uint32_t cob = d.od[key(static_cast<std::uint16_t>(0x1800 + k), 1)].value;
    if ((cob & 0x80000000u) != 0) continue;
    const std::uint32_t type = d.od[key(static_cast<std::uint16_t>(0x1800 + k), 2)].value;
    if (type == 0 || type > 240 || d.sync_count % type != 0) continue;
    const std::uint32_t n = d.od[key(static_cast<std::uint16_t>(0x1A00 + k), 0)].value;
    CanFrame f{};
    f.can_id = cob & 0x7FF;
    std::size_t pos = 0;
    for (std::uint32_t s = 1; s <= n; ++s) {
      const std::uint32_t e =
          d.od[key(static_cast<std::uint16_t>(0x1A00 + k), static_cast<std::uint8_t>(s))].value;
      const std::size_t bytes = (e & 0xFF) / 8;
      const std::uint32_t v = d.od[e >> 8].value;
      for (std::size_t b = 0; b < bytes && pos < 8; ++b)
        f.data[pos++] = static_cast<std::uint8_t>(v >> (8 * b));
    }
    f.can_dlc = static_cast<std::uint8_t>(pos);
    if (corrupt) {
      f.can_dlc = static_cast<std::uint8_t>(pos > 0 ? pos - 1 : 1);
      for (auto& b : f.data) b ^= 0x5A;
    }
    if (delay) {
      delayed_.push_back({now + std::int64_t{d.delay_us} * 1000, f});
    } else {
      send(f);
    }
  }
}

void DriveEmulator::sdo_abort_reply(Drive& d, std::uint16_t index, std::uint8_t sub,
                                    std::uint32_t code) {
  CanFrame r = make_frame(kCobSdoTx + static_cast<std::uint32_t>(d.params.node),
                          {0x80, static_cast<std::uint8_t>(index),
                           static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0, 0});
  put_u32(r.data + 4, code);
  d.sdo = Drive::Sdo::kIdle;
  send(r);
}

std::uint32_t DriveEmulator::write_object(Drive& d, std::uint16_t index, std::uint8_t sub,
                                          const std::vector<std::uint8_t>& data) {
  auto it = d.od.find(key(index, sub));
  if (it == d.od.end()) {
    auto any = d.od.lower_bound(key(index, 0));
    return (any != d.od.end() && (any->first >> 8) == index) ? kAbortNoSubindex : kAbortNoObject;
  }
  Entry& e = it->second;
  if (!e.writable) return kAbortReadOnly;
  if (e.size == 0) {
    if (data.size() > 255) return kAbortLengthHigh;
    e.text.assign(data.begin(), data.end());
    return 0;
  }
  if (data.size() > e.size) return kAbortLengthHigh;
  if (data.size() < e.size) return kAbortLengthLow;
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < data.size(); ++i) v |= static_cast<std::uint32_t>(data[i]) << (8 * i);
  // CiA 301 rules for PDO parameters.
  const bool rpdo_map = index >= 0x1600 && index <= 0x1603;
  const bool tpdo_map = index >= 0x1A00 && index <= 0x1A03;
  if (rpdo_map || tpdo_map) {
    const std::uint16_t comm = static_cast<std::uint16_t>(index - 0x200);
    if ((d.od[key(comm, 1)].value & 0x80000000u) == 0) return kAbortUnsupported;  // PDO valid
    if (sub == 0) {
      if (v > 8) return kAbortValueHigh;
      std::uint32_t bits = 0;
      for (std::uint32_t s = 1; s <= v; ++s)
        bits += d.od[key(index, static_cast<std::uint8_t>(s))].value & 0xFF;
      if (bits > 64) return kAbortPdoLength;
    } else {
      if (d.od[key(index, 0)].value != 0) return kAbortUnsupported;  // sub 0 must be 0 first
      auto m = d.od.find(v >> 8);
      if (m == d.od.end() || !m->second.mappable || m->second.size * 8u != (v & 0xFF)) {
        return kAbortNotMappable;
      }
      if (rpdo_map && !m->second.writable) return kAbortNotMappable;
    }
  }
  if ((index >= 0x1400 && index <= 0x1403) || (index >= 0x1800 && index <= 0x1803)) {
    if (sub == 1) {
      const bool was_valid = (e.value & 0x80000000u) == 0;
      const bool now_valid = (v & 0x80000000u) == 0;
      if (was_valid && now_valid && (v & 0x7FF) != (e.value & 0x7FF)) return kAbortInvalidValue;
    }
  }
  if (index == kObjModes && sub == 0) {
    const auto m = static_cast<std::int8_t>(v);
    if (m != 0 && m != kModeCsp && m != kModeCsv) return kAbortInvalidValue;
  }
  e.value = v;
  if (index == kObjControlword) apply_controlword(d, static_cast<std::uint16_t>(v));
  if (index == kObjModes) publish(d);
  return 0;
}

void DriveEmulator::handle_sdo(Drive& d, const CanFrame& f) {
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t cs = cmd >> 5;
  const std::uint32_t tx = kCobSdoTx + static_cast<std::uint32_t>(d.params.node);
  const std::uint16_t index = get_u16(f.data + 1);
  const std::uint8_t sub = f.data[3];
  auto injected = [&](std::uint16_t i, std::uint8_t s) -> std::uint32_t {
    auto it = d.aborts.find(key(i, s));
    if (it == d.aborts.end()) return 0;
    const std::uint32_t code = it->second;
    d.aborts.erase(it);
    return code;
  };
  switch (cs) {
    case kSdoCcsInitUpload: {
      if (const std::uint32_t a = injected(index, sub); a != 0)
        return sdo_abort_reply(d, index, sub, a);
      publish(d);
      auto it = d.od.find(key(index, sub));
      if (it == d.od.end()) {
        auto any = d.od.lower_bound(key(index, 0));
        return sdo_abort_reply(
            d, index, sub,
            (any != d.od.end() && (any->first >> 8) == index) ? kAbortNoSubindex : kAbortNoObject);
      }
      const Entry& e = it->second;
      if (!e.readable) return sdo_abort_reply(d, index, sub, kAbortWriteOnly);
      std::vector<std::uint8_t> bytes;
      if (e.size == 0) {
        bytes.assign(e.text.begin(), e.text.end());
      } else {
        for (int i = 0; i < e.size; ++i)
          bytes.push_back(static_cast<std::uint8_t>(e.value >> (8 * i)));
      }
      CanFrame r = make_frame(tx, {0, f.data[1], f.data[2], sub, 0, 0, 0, 0});
      if (!bytes.empty() && bytes.size() <= 4) {
        r.data[0] =
            static_cast<std::uint8_t>((kSdoScsInitUpload << 5) | ((4 - bytes.size()) << 2) | 0x03);
        std::copy(bytes.begin(), bytes.end(), r.data + 4);
        d.sdo = Drive::Sdo::kIdle;
      } else {
        r.data[0] = static_cast<std::uint8_t>((kSdoScsInitUpload << 5) | 0x01);
        put_u32(r.data + 4, static_cast<std::uint32_t>(bytes.size()));
        d.sdo = Drive::Sdo::kUpload;
        d.sdo_buf = std::move(bytes);
        d.sdo_pos = 0;
        d.sdo_toggle = 0;
        d.sdo_index = index;
        d.sdo_sub = sub;
      }
      send(r);
      return;
    }
    case kSdoCcsUploadSegment: {
      if (d.sdo != Drive::Sdo::kUpload)
        return sdo_abort_reply(d, d.sdo_index, d.sdo_sub, kAbortCommand);
      if (((cmd >> 4) & 1) != d.sdo_toggle)
        return sdo_abort_reply(d, d.sdo_index, d.sdo_sub, kAbortToggle);
      const std::size_t n = std::min<std::size_t>(7, d.sdo_buf.size() - d.sdo_pos);
      const bool last = d.sdo_pos + n >= d.sdo_buf.size();
      CanFrame r = make_frame(
          tx, {static_cast<std::uint8_t>((kSdoScsUploadSegment << 5) | (d.sdo_toggle << 4) |
                                         ((7 - n) << 1) | (last ? 1 : 0)),
               0, 0, 0, 0, 0, 0, 0});
      std::copy(d.sdo_buf.begin() + static_cast<std::ptrdiff_t>(d.sdo_pos),
                d.sdo_buf.begin() + static_cast<std::ptrdiff_t>(d.sdo_pos + n), r.data + 1);
      d.sdo_pos += n;
      d.sdo_toggle ^= 1;
      if (last) d.sdo = Drive::Sdo::kIdle;
      send(r);
      return;
    }
    case kSdoCcsInitDownload: {
      if (const std::uint32_t a = injected(index, sub); a != 0)
        return sdo_abort_reply(d, index, sub, a);
      if (cmd & 0x02) {  // expedited
        const std::size_t n = (cmd & 0x01) ? 4 - ((cmd >> 2) & 0x03) : 4;
        const std::vector<std::uint8_t> data(f.data + 4, f.data + 4 + n);
        if (const std::uint32_t a = write_object(d, index, sub, data); a != 0) {
          return sdo_abort_reply(d, index, sub, a);
        }
        d.sdo = Drive::Sdo::kIdle;
        send(make_frame(tx, {static_cast<std::uint8_t>(kSdoScsInitDownload << 5), f.data[1],
                             f.data[2], sub, 0, 0, 0, 0}));
        return;
      }
      if (d.od.find(key(index, sub)) == d.od.end())
        return sdo_abort_reply(d, index, sub, kAbortNoObject);
      d.sdo = Drive::Sdo::kDownload;
      d.sdo_buf.clear();
      d.sdo_toggle = 0;
      d.sdo_index = index;
      d.sdo_sub = sub;
      send(make_frame(tx, {static_cast<std::uint8_t>(kSdoScsInitDownload << 5), f.data[1],
                           f.data[2], sub, 0, 0, 0, 0}));
      return;
    }
    case kSdoCcsDownloadSegment: {
      if (d.sdo != Drive::Sdo::kDownload)
        return sdo_abort_reply(d, d.sdo_index, d.sdo_sub, kAbortCommand);
      if (((cmd >> 4) & 1) != d.sdo_toggle)
        return sdo_abort_reply(d, d.sdo_index, d.sdo_sub, kAbortToggle);
      const std::size_t n = 7 - ((cmd >> 1) & 0x07);
      d.sdo_buf.insert(d.sdo_buf.end(), f.data + 1, f.data + 1 + n);
      const std::uint8_t toggle = d.sdo_toggle;
      d.sdo_toggle ^= 1;
      if (cmd & 0x01) {
        if (const std::uint32_t a = write_object(d, d.sdo_index, d.sdo_sub, d.sdo_buf); a != 0) {
          return sdo_abort_reply(d, d.sdo_index, d.sdo_sub, a);
        }
        d.sdo = Drive::Sdo::kIdle;
      }
      send(make_frame(tx, {static_cast<std::uint8_t>((kSdoScsDownloadSegment << 5) | (toggle << 4)),
                           0, 0, 0, 0, 0, 0, 0}));
      return;
    }
    case kSdoCsAbort:
      d.sdo = Drive::Sdo::kIdle;
      return;
    default:
      return sdo_abort_reply(d, index, sub, kAbortCommand);
  }
}

// --- fault injection ---

void DriveEmulator::lose_tpdos(int node, int syncs) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) d->lose = syncs;
}
void DriveEmulator::delay_tpdos(int node, int delay_us, int syncs) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) {
    d->delay_us = delay_us;
    d->delay_count = syncs;
  }
}
void DriveEmulator::corrupt_tpdos(int node, int syncs) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) d->corrupt = syncs;
}
void DriveEmulator::bus_off() {
  std::lock_guard lock(mutex_);
  CanFrame e{};
  e.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  e.can_dlc = CAN_ERR_DLC;
  (void)t_->send(e);
  bus_off_ = true;
}
void DriveEmulator::bus_recover() {
  std::lock_guard lock(mutex_);
  bus_off_ = false;
  CanFrame e{};
  e.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  e.can_dlc = CAN_ERR_DLC;
  (void)t_->send(e);
}
void DriveEmulator::stop_heartbeat(int node, bool stop) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) d->no_heartbeat = stop;
}
void DriveEmulator::emergency(int node, std::uint16_t code, std::uint8_t reg,
                              std::array<std::uint8_t, 5> msef, bool enter_fault) {
  std::lock_guard lock(mutex_);
  Drive* d = find(node);
  if (d == nullptr) return;
  if (enter_fault) {
    d->ds = DriveState::kFault;
    d->od[key(kObjErrorCode, 0)].value = code;
    d->od[key(0x1001, 0)].value = reg;
    publish(*d);
  }
  send(make_frame(kCobEmcy + static_cast<std::uint32_t>(node),
                  {static_cast<std::uint8_t>(code), static_cast<std::uint8_t>(code >> 8), reg,
                   msef[0], msef[1], msef[2], msef[3], msef[4]}));
}
void DriveEmulator::fault_silently(int node, std::uint16_t code) {
  std::lock_guard lock(mutex_);
  Drive* d = find(node);
  if (d == nullptr) return;
  d->ds = DriveState::kFault;
  d->od[key(kObjErrorCode, 0)].value = code;
  publish(*d);
}
void DriveEmulator::sdo_abort(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t code) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) d->aborts[key(index, sub)] = code;
}
void DriveEmulator::refuse_enable(int node, bool refuse) {
  std::lock_guard lock(mutex_);
  if (Drive* d = find(node)) d->refuse_enable = refuse;
}
void DriveEmulator::clear_faults() {
  std::lock_guard lock(mutex_);
  for (auto& d : drives_) {
    d.lose = d.corrupt = d.delay_count = 0;
    d.no_heartbeat = false;
    d.refuse_enable = false;
    d.aborts.clear();
  }
}

// --- inspection ---

std::optional<std::uint32_t> DriveEmulator::object(int node, std::uint16_t index,
                                                   std::uint8_t sub) const {
  std::lock_guard lock(mutex_);
  const Drive* d = find(node);
  if (d == nullptr) return std::nullopt;
  auto it = d->od.find(key(index, sub));
  if (it == d->od.end() || it->second.size == 0) return std::nullopt;
  return it->second.value;
}
DriveState DriveEmulator::state(int node) const {
  std::lock_guard lock(mutex_);
  const Drive* d = find(node);
  return d ? d->ds : DriveState::kNotReadyToSwitchOn;
}
NmtState DriveEmulator::nmt_state(int node) const {
  std::lock_guard lock(mutex_);
  const Drive* d = find(node);
  return d ? d->nmt : NmtState::kUnknown;
}
std::int32_t DriveEmulator::position(int node) const {
  std::lock_guard lock(mutex_);
  const Drive* d = find(node);
  return d ? static_cast<std::int32_t>(std::lround(d->pos)) : 0;
}
double DriveEmulator::velocity(int node) const {
  std::lock_guard lock(mutex_);
  const Drive* d = find(node);
  return d ? d->vel : 0.0;
}

}  // namespace sai::hal::socketcan
