// sai-netem: network impairment proxy between operator clients and sai-host (tools/netem/
// netem.hpp). Clients connect to --listen instead of sai-host's endpoint.
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "tools/netem/netem.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr const char* kUsage = R"(usage: sai-netem --listen EP --connect EP [options]

Sits between operator clients (saictl, GUIs, libsai_client) and an --insecure sai-host and
impairs the link: clients connect to --listen, sai-netem connects to sai-host's --listen.
Requests (ROUTER/DEALER, one upstream session per client) and telemetry (PUB/SUB) both pass.

  --listen EP          where clients connect (tcp://127.0.0.1:7510 = requests on 7510,
                       telemetry on 7511; or ipc://PATH)
  --connect EP         sai-host's --listen (default tcp://127.0.0.1:7500)
  --delay MS           one-way delay of every message (default 0)
  --jitter MS          latency uniform in [delay - jitter, delay + jitter] (default 0); a jitter
                       larger than the gap between two messages reorders them
  --loss P             probability a message is dropped: 0..1 or N% (default 0)
  --reorder P          probability a message skips the delay and overtakes the queued ones, as
                       Linux netem's reorder (default 0)
  --request-KNOB V, --reply-KNOB V, --telemetry-KNOB V
                       the same knobs for one direction only (KNOB: delay, jitter, loss,
                       reorder), e.g. --telemetry-loss 20%
  --seed N             seed of the random decisions (default 1): same seed, same decisions
  --duration S         stop after S seconds (default 0: until SIGINT / SIGTERM)
  -h, --help           this text
On exit it prints per direction: messages in, out, dropped, reordered.
)";

sai::Result<double> parse_value(const std::string& flag, const std::string& v, bool probability) {
  std::string s = v;
  double scale = 1.0;
  if (probability && !s.empty() && s.back() == '%') {
    s.pop_back();
    scale = 0.01;
  }
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(d)) {
    return sai::make_error(sai::ErrorCode::kInvalidArgument,
                           flag + ": '" + v + "' is not a number" +
                               (probability ? " (give 0..1 or N%)" : " (milliseconds)"));
  }
  return d * scale;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sai::netem;
  NetemOptions o;
  o.connect = "tcp://127.0.0.1:7500";
  double duration = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "-h" || f == "--help") {
      std::cout << kUsage;
      return 0;
    }
    if (i + 1 >= argc) {
      std::cerr << "sai-netem: " << f << " needs a value (see --help)\n";
      return 2;
    }
    const std::string v = argv[++i];
    if (f == "--listen") {
      o.listen = v;
      continue;
    }
    if (f == "--connect") {
      o.connect = v;
      continue;
    }
    if (f == "--seed" || f == "--duration") {
      auto d = parse_value(f, v, false);
      if (!d || *d < 0) {
        std::cerr << "sai-netem: " << f << ": '" << v << "' must be a number >= 0\n";
        return 2;
      }
      if (f == "--seed")
        o.seed = static_cast<std::uint64_t>(*d);
      else
        duration = *d;
      continue;
    }
    // Impairment knobs: --KNOB or --DIR-KNOB.
    std::string name = f.substr(0, 2) == "--" ? f.substr(2) : f;
    std::vector<ImpairmentConfig*> dirs{&o.requests, &o.replies, &o.telemetry};
    for (const auto& [prefix, dir] :
         {std::pair{"request-", &o.requests}, std::pair{"reply-", &o.replies},
          std::pair{"telemetry-", &o.telemetry}}) {
      const std::string p = prefix;
      if (name.rfind(p, 0) == 0) {
        name = name.substr(p.size());
        dirs = {dir};
      }
    }
    const bool prob = name == "loss" || name == "reorder";
    if (name != "delay" && name != "jitter" && !prob) {
      std::cerr << "sai-netem: unknown option '" << f << "' (see --help)\n";
      return 2;
    }
    auto d = parse_value(f, v, prob);
    if (!d) {
      std::cerr << "sai-netem: " << d.error().message << "\n";
      return 2;
    }
    for (auto* c : dirs) {
      if (name == "delay")
        c->delay_ms = *d;
      else if (name == "jitter")
        c->jitter_ms = *d;
      else if (name == "loss")
        c->loss = *d;
      else
        c->reorder = *d;
      if (auto ok = validate(*c); !ok) {
        std::cerr << "sai-netem: " << f << ": " << ok.error().message << "\n";
        return 2;
      }
    }
  }
  if (o.listen.empty()) {
    std::cerr << "sai-netem: --listen EP is required (see --help)\n";
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::thread timer;
  if (duration > 0) {
    timer = std::thread([duration] {
      const auto end = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(static_cast<long>(duration * 1000));
      while (!g_stop.load() && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      g_stop.store(true);
    });
  }
  std::cerr << "sai-netem: " << o.listen << " -> " << o.connect << " (seed " << o.seed << ")\n";
  auto r = run_proxy(o, g_stop);
  g_stop.store(true);
  if (timer.joinable()) timer.join();
  if (!r) {
    std::cerr << r.error().message << "\n";
    return 2;
  }
  std::cout << to_string(*r);
  return 0;
}
