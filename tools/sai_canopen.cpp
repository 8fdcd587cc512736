// sai-canopen: bring-up tool for CANopen / CiA 402 buses (issue 17 §3).
//   emulate  serve emulated CiA 402 drives on an interface (e.g. vcan0), so sai-rt --hal canopen
//            can run against them from another process
//   scan     find the nodes that answer an SDO read of 0x1000 (device type) and 0x1018 (identity)
//   nmt      send an NMT command (start, stop, preop, reset, reset-comm) to a node or all
//   sdo      read or write one object (expedited or segmented)
//   dump     print every frame with its CANopen meaning (like candump, decoded)
// --iface emulator runs emulated drives in-process on a socket pair, to try the tool anywhere.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hal/socketcan/can_transport.hpp"
#include "hal/socketcan/canopen.hpp"
#include "hal/socketcan/emulator/drive_emulator.hpp"
#include "hal/socketcan/sdo_client.hpp"
#include "shared/cli/cli.hpp"
#include "shared/realtime/clock.hpp"

namespace {

using namespace sai;
using namespace sai::hal::socketcan;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

struct Args {
  std::vector<std::string> pos;
  std::string iface;
  std::string nodes;
  std::string emulate_nodes = "1-7";
  std::optional<int> timeout_ms;
  double seconds = 0.0;
  long count = -1;
  int size = 4;
  bool string = false;
};

[[noreturn]] void fail(const std::string& m, int rc = 2) {
  std::cerr << "sai-canopen: " << m << "\n";
  std::exit(rc);
}

long number(const std::string& what, const std::string& v) {
  char* end = nullptr;
  const long n = std::strtol(v.c_str(), &end, 0);
  if (v.empty() || *end != '\0') fail(what + ": '" + v + "' is not a number (decimal or 0x-hex)");
  return n;
}

std::vector<int> node_range(const std::string& spec, const std::string& what) {
  std::vector<int> out;
  std::size_t start = 0;
  while (start <= spec.size()) {
    const std::size_t comma = spec.find(',', start);
    const std::string part =
        spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const std::size_t dash = part.find('-');
    const long a = number(what, dash == std::string::npos ? part : part.substr(0, dash));
    const long b = dash == std::string::npos ? a : number(what, part.substr(dash + 1));
    if (a < 1 || b > 127 || a > b)
      fail(what + ": '" + part + "' is not a node range within 1..127");
    for (long n = a; n <= b; ++n) out.push_back(static_cast<int>(n));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

Args parse(int argc, char** argv) {
  Args a;
  CLI::App app{
      "sai-canopen: bring-up tool for CANopen / CiA 402 buses (docs/canopen.md).\n"
      "commands:\n"
      "  emulate [--nodes 1-7] [--seconds S]     emulated CiA 402 drives on IF until SIGINT (or S "
      "s)\n"
      "  scan [--nodes 1-127] [--timeout-ms 20]  the nodes that answer SDO reads of 0x1000/0x1018\n"
      "  nmt start|stop|preop|reset|reset-comm NODE|all\n"
      "  sdo read NODE INDEX SUB [--string]\n"
      "  sdo write NODE INDEX SUB VALUE [--size 1|2|4 | --string]\n"
      "  dump [--seconds S] [--count N]          decoded frames, one per line\n"
      "Numbers may be decimal or 0x-hex. Bring a real bus up first:\n"
      "  ip link set can0 up type can bitrate 1000000",
      "sai-canopen"};
  app.add_option("command", a.pos, "COMMAND and its arguments (see above)");
  app.add_option("--iface", a.iface,
                 "CAN interface (can0, vcan0), or 'emulator' for drives emulated in-process");
  app.add_option("--nodes", a.nodes, "node range, e.g. 1-7 or 1,3,5");
  app.add_option("--emulate-nodes", a.emulate_nodes, "the nodes of --iface emulator")
      ->capture_default_str();
  std::string timeout, seconds, count, size;
  app.add_option("--timeout-ms", timeout, "SDO timeout, 1..60000 (default 200; scan: 20)");
  app.add_option("--seconds", seconds, "emulate / dump for S s (default 0: until SIGINT)");
  app.add_option("--count", count, "dump: stop after N frames");
  app.add_option("--size", size, "sdo write: object size 1, 2 or 4 (default 4)");
  app.add_flag("--string", a.string, "sdo: the value is a string (segmented transfer)");
  if (auto rc = sai::cli::parse(app, argc, argv)) std::exit(*rc);
  if (!timeout.empty()) {
    a.timeout_ms = static_cast<int>(number("--timeout-ms", timeout));
    if (*a.timeout_ms < 1 || *a.timeout_ms > 60000) fail("--timeout-ms must be in 1..60000");
  }
  if (!seconds.empty()) a.seconds = static_cast<double>(number("--seconds", seconds));
  if (!count.empty()) a.count = number("--count", count);
  if (!size.empty()) {
    a.size = static_cast<int>(number("--size", size));
    if (a.size != 1 && a.size != 2 && a.size != 4) fail("--size must be 1, 2 or 4");
  }
  if (a.pos.empty()) fail("a command is required: emulate, scan, nmt, sdo or dump (see --help)");
  if (a.iface.empty()) fail("--iface IF is required (can0, vcan0, or emulator)");
  return a;
}

struct Bus {
  std::unique_ptr<CanTransport> transport;
  std::unique_ptr<DriveEmulator> emulator;
};

Bus open_bus(const Args& a) {
  Bus b;
  if (a.iface == "emulator") {
    auto pair = SocketPairTransport::create_pair("emulator");
    if (!pair) fail(pair.error().message, 3);
    std::vector<EmulatedDriveParams> drives;
    for (int n : node_range(a.emulate_nodes, "--emulate-nodes"))
      drives.push_back({n, 0.005, 0, "sai emulated CiA 402 drive"});
    b.emulator = std::make_unique<DriveEmulator>(std::move(pair->second), drives);
    b.emulator->start();
    b.transport = std::move(pair->first);
    return b;
  }
  auto t = SocketCanTransport::open(a.iface);
  if (!t) fail(t.error().message, 3);
  b.transport = std::move(*t);
  return b;
}

int cmd_emulate(const Args& a) {
  if (a.iface == "emulator") fail("emulate needs a real interface (--iface vcan0), not 'emulator'");
  auto t = SocketCanTransport::open(a.iface);
  if (!t) fail(t.error().message, 3);
  std::vector<EmulatedDriveParams> drives;
  for (int n : node_range(a.nodes.empty() ? "1-7" : a.nodes, "--nodes"))
    drives.push_back({n, 0.005, 0, "sai emulated CiA 402 drive"});
  DriveEmulator emu(std::move(*t), drives);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  emu.start();
  std::cerr << "sai-canopen: emulating " << drives.size() << " CiA 402 drive(s) on " << a.iface
            << " (SIGINT to stop)\n";
  const std::int64_t t0 = realtime::monotonic_ns();
  while (!g_stop.load()) {
    if (a.seconds > 0 && (realtime::monotonic_ns() - t0) * 1e-9 >= a.seconds) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  emu.stop();
  std::cerr << "sai-canopen: " << emu.syncs() << " SYNCs served\n";
  return 0;
}

int cmd_scan(const Args& a) {
  Bus b = open_bus(a);
  SdoClient sdo(*b.transport, a.timeout_ms.value_or(20));
  int found = 0;
  for (int n : node_range(a.nodes.empty() ? "1-127" : a.nodes, "--nodes")) {
    auto type = sdo.read_u32(n, 0x1000, 0);
    if (!type) continue;
    ++found;
    auto vendor = sdo.read_u32(n, 0x1018, 1);
    auto product = sdo.read_u32(n, 0x1018, 2);
    auto name = sdo.read_string(n, 0x1008, 0);
    std::printf("node %3d  device type 0x%08X%s  vendor 0x%08X  product 0x%08X  %s\n", n, *type,
                (*type & 0xFFFF) == 402 ? " (CiA 402)" : "", vendor ? *vendor : 0u,
                product ? *product : 0u, name ? name->c_str() : "");
  }
  std::printf("%d node(s) found on %s\n", found, b.transport->name().c_str());
  return found > 0 ? 0 : 1;
}

int cmd_nmt(const Args& a) {
  if (a.pos.size() != 3)
    fail("nmt needs a command and a node: nmt start|stop|preop|reset|reset-comm NODE|all");
  const std::string& c = a.pos[1];
  NmtCommand cmd;
  if (c == "start")
    cmd = NmtCommand::kStart;
  else if (c == "stop")
    cmd = NmtCommand::kStop;
  else if (c == "preop")
    cmd = NmtCommand::kPreOperational;
  else if (c == "reset")
    cmd = NmtCommand::kResetNode;
  else if (c == "reset-comm")
    cmd = NmtCommand::kResetCommunication;
  else
    fail("nmt: unknown command '" + c + "'; use start, stop, preop, reset or reset-comm");
  const int node = a.pos[2] == "all" ? 0 : static_cast<int>(number("node", a.pos[2]));
  if (node < 0 || node > 127) fail("nmt: node " + a.pos[2] + " is outside 1..127 (or all)");
  Bus b = open_bus(a);
  SdoClient bus(*b.transport, a.timeout_ms.value_or(200));
  if (auto r = bus.nmt(cmd, node); !r) fail(r.error().message, 3);
  std::printf("%s\n", describe_frame(nmt_frame(cmd, node)).c_str());
  // Show the answers (boot-ups, heartbeats) for a moment.
  bus.wait_for(
      [](const CanFrame& f) {
        std::printf("%s\n", describe_frame(f).c_str());
        return false;
      },
      300);
  return 0;
}

int cmd_sdo(const Args& a) {
  if (a.pos.size() < 5) fail("sdo read NODE INDEX SUB | sdo write NODE INDEX SUB VALUE");
  const std::string& op = a.pos[1];
  const long node = number("node", a.pos[2]);
  const long index = number("index", a.pos[3]);
  const long sub = number("sub-index", a.pos[4]);
  if (node < 1 || node > 127) fail("sdo: node " + a.pos[2] + " is outside 1..127");
  if (index < 0 || index > 0xFFFF || sub < 0 || sub > 0xFF)
    fail("sdo: index must be 0..0xFFFF, sub 0..0xFF");
  Bus b = open_bus(a);
  SdoClient sdo(*b.transport, a.timeout_ms.value_or(200));
  const auto i = static_cast<std::uint16_t>(index);
  const auto s = static_cast<std::uint8_t>(sub);
  if (op == "read") {
    auto d = sdo.upload(static_cast<int>(node), i, s);
    if (!d) fail(d.error().message, 3);
    if (a.string) {
      std::printf("%s\n", std::string(d->begin(), d->end()).c_str());
    } else if (d->size() <= 4 && !d->empty()) {
      std::uint32_t v = 0;
      for (std::size_t k = 0; k < d->size(); ++k)
        v |= static_cast<std::uint32_t>((*d)[k]) << (8 * k);
      std::printf("0x%04lX:%02lX = %u (0x%X, %zu bytes)\n", index, sub, v, v, d->size());
    } else {
      std::printf("0x%04lX:%02lX = %zu bytes:", index, sub, d->size());
      for (auto c : *d) std::printf(" %02X", c);
      std::printf("\n");
    }
    return 0;
  }
  if (op == "write") {
    if (a.pos.size() != 6) fail("sdo write NODE INDEX SUB VALUE");
    Result<void> r;
    if (a.string) {
      r = sdo.download(static_cast<int>(node), i, s, {a.pos[5].begin(), a.pos[5].end()});
    } else {
      r = sdo.write(static_cast<int>(node), i, s,
                    static_cast<std::uint32_t>(number("value", a.pos[5])), a.size);
    }
    if (!r) fail(r.error().message, 3);
    std::printf("0x%04lX:%02lX written\n", index, sub);
    return 0;
  }
  fail("sdo: unknown operation '" + op + "'; use read or write");
}

int cmd_dump(const Args& a) {
  Bus b = open_bus(a);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const std::int64_t t0 = realtime::monotonic_ns();
  long n = 0;
  CanFrame f;
  while (!g_stop.load() && (a.count < 0 || n < a.count)) {
    const double t = (realtime::monotonic_ns() - t0) * 1e-9;
    if (a.seconds > 0 && t >= a.seconds) break;
    if (!b.transport->wait_readable(50)) continue;
    while (b.transport->receive(f) == IoResult::kOk && (a.count < 0 || n < a.count)) {
      std::printf("%10.6f  %s\n", (realtime::monotonic_ns() - t0) * 1e-9,
                  describe_frame(f).c_str());
      ++n;
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  const std::string& c = a.pos[0];
  if (c == "emulate") return cmd_emulate(a);
  if (c == "scan") return cmd_scan(a);
  if (c == "nmt") return cmd_nmt(a);
  if (c == "sdo") return cmd_sdo(a);
  if (c == "dump") return cmd_dump(a);
  fail("unknown command '" + c + "'; use emulate, scan, nmt, sdo or dump (see --help)");
}
