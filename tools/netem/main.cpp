// sai-netem: network impairment proxy between operator clients and sai-host (tools/netem/
// netem.hpp). Clients connect to --listen instead of sai-host's endpoint.
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <string>
#include <utility>
#include <vector>

#include "shared/cli/cli.hpp"
#include "tools/netem/netem.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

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
  CLI::App app{
      "sai-netem: sits between operator clients (saictl, GUIs, libsai_client) and an --insecure "
      "sai-host and impairs the link: clients connect to --listen, sai-netem connects to "
      "sai-host's --listen. Requests (ROUTER/DEALER, one upstream session per client) and "
      "telemetry (PUB/SUB) both pass. On exit it prints per direction: messages in, out, dropped, "
      "reordered.",
      "sai-netem"};
  app.add_option("--listen", o.listen,
                 "where clients connect (tcp://127.0.0.1:7510 = requests on 7510, telemetry on "
                 "7511; or ipc://PATH)");
  app.add_option("--connect", o.connect, "sai-host's --listen")->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the random decisions: same seed, same decisions")
      ->capture_default_str();
  app.add_option("--duration", duration, "stop after S seconds (0: until SIGINT / SIGTERM)")
      ->check(sai::cli::non_negative())
      ->capture_default_str();
  // Impairment knobs: --KNOB for every direction, --DIR-KNOB for one (applied after the
  // all-direction value, so it wins whatever the order on the command line).
  std::string bad;
  const std::vector<std::pair<std::string, std::vector<ImpairmentConfig*>>> dirs{
      {"", {&o.requests, &o.replies, &o.telemetry}},
      {"request-", {&o.requests}},
      {"reply-", {&o.replies}},
      {"telemetry-", {&o.telemetry}}};
  const std::vector<std::pair<std::string, std::string>> knobs{
      {"delay", "one-way delay of every message, ms (default 0)"},
      {"jitter",
       "latency uniform in [delay - jitter, delay + jitter], ms (default 0); a jitter "
       "larger than the gap between two messages reorders them"},
      {"loss", "probability a message is dropped: 0..1 or N% (default 0)"},
      {"reorder",
       "probability a message skips the delay and overtakes the queued ones, as Linux "
       "netem's reorder (default 0)"}};
  for (const auto& [prefix, targets] : dirs) {
    for (const auto& [knob, what] : knobs) {
      const std::string flag = "--" + prefix + knob;
      const bool prob = knob == "loss" || knob == "reorder";
      app.add_option_function<std::string>(
          flag,
          [&bad, flag, prob, which = knob, into = targets](const std::string& v) {
            auto d = parse_value(flag, v, prob);
            if (!d) {
              if (bad.empty()) bad = d.error().message;
              return;
            }
            for (auto* c : into) {
              if (which == "delay")
                c->delay_ms = *d;
              else if (which == "jitter")
                c->jitter_ms = *d;
              else if (which == "loss")
                c->loss = *d;
              else
                c->reorder = *d;
              if (auto ok = validate(*c); !ok && bad.empty())
                bad = flag + ": " + ok.error().message;
            }
          },
          prefix.empty() ? what : "the same, " + prefix.substr(0, prefix.size() - 1) + "s only");
    }
  }
  if (auto rc = sai::cli::parse(app, argc, argv)) return *rc;
  if (!bad.empty()) {
    std::cerr << "sai-netem: " << bad << "\n";
    return 2;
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
