// DriveEmulator: N emulated CiA 402 drives (CiA 301 slaves) on one CanTransport, to develop and
// test the canopen HAL and a bus configuration without hardware. Each drive has an object
// dictionary subset (0x1000 device type, 0x1001, 0x1008 name, 0x1017 heartbeat, 0x1018 identity,
// RPDO/TPDO 1..4 communication + mapping 0x1400/0x1600/0x1800/0x1A00 with CiA 301 rules for
// changing them, 0x2000 a writable string, 0x603F, 0x6040, 0x6041, 0x6060/0x6061, 0x6064,
// 0x606C, 0x6077, 0x607A, 0x607D, 0x607F, 0x6085, 0x608F, 0x6091, 0x60FF), NMT (boot-up,
// start/stop/pre-operational, reset node/communication), an SDO server (expedited and
// segmented, abort codes), RPDOs applied and TPDOs sent on SYNC per their mapping, the 402 state
// machine, a heartbeat producer, and a first-order motor (velocity lag, velocity limit 0x607F,
// quick-stop ramp 0x6085, software position limits 0x607D) in modes 9 (CSV) and 8 (CSP).
// Runs on its own thread (start()) or stepped by hand (poll_once()); the far end is the master.
// Fault injection (thread-safe): lost / late / corrupted TPDOs, bus-off, heartbeat loss, an EMCY
// with a chosen code (optionally faulting the drive), an SDO abort on one object, a drive that
// refuses to enable. This is a test and bring-up tool, not RT code: it allocates and locks.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/socketcan/can_transport.hpp"
#include "hal/socketcan/canopen.hpp"

namespace sai::hal::socketcan {

struct EmulatedDriveParams {
  int node = 1;
  double motor_tau_s = 0.005;
  std::int32_t initial_position = 0;  // counts
  std::string name = "sai emulated CiA 402 drive";
};

class DriveEmulator {
 public:
  DriveEmulator(std::unique_ptr<CanTransport> transport, std::vector<EmulatedDriveParams> drives);
  ~DriveEmulator();
  DriveEmulator(const DriveEmulator&) = delete;
  DriveEmulator& operator=(const DriveEmulator&) = delete;

  // Sends every drive's boot-up message and serves the bus on a thread until stop().
  void start();
  void stop();
  // Without the thread: waits up to timeout_ms for frames and handles them and the timers.
  void poll_once(int timeout_ms);

  // --- fault injection (any thread) ---
  void lose_tpdos(int node, int syncs);  // the next `syncs` SYNCs get no TPDO (-1: until cleared)
  void delay_tpdos(int node, int delay_us, int syncs);
  void corrupt_tpdos(int node, int syncs);  // wrong length (what a CRC-failing frame becomes)
  void bus_off();                           // error frame "bus-off", then silence
  void bus_recover();                       // error frame "restarted", then normal
  void stop_heartbeat(int node, bool stop = true);
  void emergency(int node, std::uint16_t code, std::uint8_t error_register,
                 std::array<std::uint8_t, 5> manufacturer, bool enter_fault = true);
  // The drive enters Fault with 0x603F = code but its EMCY is lost (only the statusword tells).
  void fault_silently(int node, std::uint16_t code);
  void sdo_abort(int node, std::uint16_t index, std::uint8_t sub, std::uint32_t code);
  void refuse_enable(int node, bool refuse = true);
  void clear_faults();

  // --- inspection (any thread) ---
  std::optional<std::uint32_t> object(int node, std::uint16_t index, std::uint8_t sub) const;
  DriveState state(int node) const;
  NmtState nmt_state(int node) const;
  std::int32_t position(int node) const;
  double velocity(int node) const;  // counts/s
  std::uint64_t syncs() const { return syncs_.load(); }
  std::uint64_t frames_in() const { return frames_in_.load(); }
  int drive_count() const { return static_cast<int>(drives_.size()); }

 private:
  struct Entry {
    std::uint8_t size = 4;  // bytes; 0 = visible string
    bool readable = true;
    bool writable = false;
    bool mappable = false;
    std::uint32_t value = 0;
    std::uint32_t initial = 0;
    std::string text;
    std::string initial_text;
  };
  struct Drive {
    EmulatedDriveParams params;
    std::map<std::uint32_t, Entry> od;
    NmtState nmt = NmtState::kBootUp;
    DriveState ds = DriveState::kSwitchOnDisabled;
    double pos = 0.0;  // counts
    double vel = 0.0;  // counts/s
    double torque = 0.0;
    std::uint16_t last_cw = 0;
    bool limit_active = false;
    std::array<std::array<std::uint8_t, 8>, 4> rpdo_data{};
    std::array<std::uint8_t, 4> rpdo_len{};
    std::array<bool, 4> rpdo_new{};
    std::int64_t last_sync_ns = 0;
    std::int64_t last_hb_ns = 0;
    std::uint64_t sync_count = 0;
    // SDO server
    enum class Sdo : std::uint8_t { kIdle, kUpload, kDownload } sdo = Sdo::kIdle;
    std::uint16_t sdo_index = 0;
    std::uint8_t sdo_sub = 0;
    std::vector<std::uint8_t> sdo_buf;
    std::size_t sdo_pos = 0;
    std::uint8_t sdo_toggle = 0;
    // injected faults
    int lose = 0, corrupt = 0, delay_count = 0, delay_us = 0;
    bool no_heartbeat = false;
    bool refuse_enable = false;
    std::map<std::uint32_t, std::uint32_t> aborts;
  };
  struct Delayed {
    std::int64_t due_ns;
    CanFrame frame;
  };

  static std::uint32_t key(std::uint16_t index, std::uint8_t sub) {
    return (static_cast<std::uint32_t>(index) << 8) | sub;
  }
  void init_od(Drive& d);
  void boot(Drive& d, bool reset_all);
  Drive* find(int node);
  const Drive* find(int node) const;
  void handle(const CanFrame& f, std::int64_t now);
  void handle_nmt(Drive& d, NmtCommand c);
  void handle_sdo(Drive& d, const CanFrame& f);
  void handle_sync(Drive& d, std::int64_t now);
  void apply_rpdo(Drive& d, int k);
  void apply_controlword(Drive& d, std::uint16_t cw);
  void publish(Drive& d);
  void send_tpdos(Drive& d, std::int64_t now);
  void timers(std::int64_t now);
  // Checks and stores an SDO write; 0 or an abort code.
  std::uint32_t write_object(Drive& d, std::uint16_t index, std::uint8_t sub,
                             const std::vector<std::uint8_t>& data);
  void sdo_abort_reply(Drive& d, std::uint16_t index, std::uint8_t sub, std::uint32_t code);
  void send(const CanFrame& f);
  void run();

  std::unique_ptr<CanTransport> t_;
  std::vector<Drive> drives_;
  std::vector<Delayed> delayed_;
  mutable std::mutex mutex_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> syncs_{0};
  std::atomic<std::uint64_t> frames_in_{0};
  bool bus_off_ = false;
  bool booted_ = false;
};

}  // namespace sai::hal::socketcan
