// sai-netem: a network impairment proxy between operator clients and sai-host (docs/safety.md
// "Fault campaign", README "Testing a GUI on a bad network"). It binds the operator endpoints a
// client connects to (ROUTER for requests, PUB for telemetry) and connects to sai-host's
// (one DEALER per client session, so sai-host still sees one session per client; SUB for the
// telemetry), and passes every message through an Impairment per direction: delay + uniform
// jitter, loss, and netem-style reordering (a reordered message skips the delay queue and so
// overtakes the ones before it). Seeded: the same seed and message sequence give the same
// decisions. CURVE is not proxied (a proxy cannot be a transparent CURVE peer): use it in front
// of an --insecure sai-host on a development machine.
#pragma once

#include <atomic>
#include <cstdint>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::netem {

struct ImpairmentConfig {
  double delay_ms = 0.0;
  double jitter_ms = 0.0;  // latency uniform in [delay - jitter, delay + jitter], at least 0
  double loss = 0.0;       // probability a message is dropped
  double reorder = 0.0;    // probability a message is sent at once, overtaking queued ones
};

// "--delay 20" style validation: what was wrong, which value.
Result<void> validate(const ImpairmentConfig& c);

struct Decision {
  bool drop = false;
  bool reordered = false;
  std::int64_t latency_ns = 0;
};

// Decides the fate of each message of one direction (deterministic for a seed).
class Impairment {
 public:
  Impairment(ImpairmentConfig config, std::uint64_t seed) : config_(config), rng_(seed) {}
  Decision decide();
  const ImpairmentConfig& config() const { return config_; }

 private:
  ImpairmentConfig config_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> u01_{0.0, 1.0};
};

// Messages held back until their due time (ties keep their arrival order).
template <class Msg>
class DelayQueue {
 public:
  void push(std::int64_t due_ns, Msg m) { q_.push(Item{due_ns, ++order_, std::move(m)}); }
  bool ready(std::int64_t now_ns) const { return !q_.empty() && q_.top().due <= now_ns; }
  Msg pop() {
    Msg m = std::move(const_cast<Item&>(q_.top()).msg);
    q_.pop();
    return m;
  }
  std::int64_t next_due() const { return q_.empty() ? INT64_MAX : q_.top().due; }
  std::size_t size() const { return q_.size(); }

 private:
  struct Item {
    std::int64_t due;
    std::uint64_t order;
    Msg msg;
    bool operator>(const Item& o) const { return due != o.due ? due > o.due : order > o.order; }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q_;
  std::uint64_t order_ = 0;
};

struct NetemOptions {
  std::string listen;   // where clients connect (operator endpoint form: tcp://H:P or ipc://X)
  std::string connect;  // sai-host's --listen
  ImpairmentConfig requests;   // client -> sai-host
  ImpairmentConfig replies;    // sai-host -> client (request replies)
  ImpairmentConfig telemetry;  // sai-host -> clients (PUB)
  std::uint64_t seed = 1;
  int max_sessions = 64;
};

struct DirectionStats {
  std::uint64_t in = 0, out = 0, dropped = 0, reordered = 0;
};
struct NetemStats {
  DirectionStats requests, replies, telemetry;
  std::uint64_t sessions = 0;
};

std::string to_string(const NetemStats& s);

// Binds, connects and proxies until `stop` is set. Errors name the endpoint and the fix.
Result<NetemStats> run_proxy(const NetemOptions& options, const std::atomic<bool>& stop);

}  // namespace sai::netem
