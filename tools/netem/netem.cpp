#include "tools/netem/netem.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <zmq.hpp>

#include "proto/endpoint.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::netem {

Result<void> validate(const ImpairmentConfig& c) {
  auto bad = [](const std::string& what, double v, const std::string& range) {
    return make_error(ErrorCode::kInvalidArgument,
                      what + " = " + std::to_string(v) + " is outside " + range);
  };
  if (!std::isfinite(c.delay_ms) || c.delay_ms < 0 || c.delay_ms > 60000) {
    return bad("delay", c.delay_ms, "0..60000 ms");
  }
  if (!std::isfinite(c.jitter_ms) || c.jitter_ms < 0 || c.jitter_ms > 60000) {
    return bad("jitter", c.jitter_ms, "0..60000 ms");
  }
  if (!std::isfinite(c.loss) || c.loss < 0 || c.loss > 1) return bad("loss", c.loss, "0..1");
  if (!std::isfinite(c.reorder) || c.reorder < 0 || c.reorder > 1) {
    return bad("reorder", c.reorder, "0..1");
  }
  return {};
}

Decision Impairment::decide() {
  Decision d;
  // Always draw the same number of variates, so one knob does not shift the others' sequence.
  const double l = u01_(rng_);
  const double r = u01_(rng_);
  const double j = u01_(rng_);
  d.drop = l < config_.loss;
  d.reordered = !d.drop && r < config_.reorder;
  if (!d.reordered) {
    const double ms = std::max(0.0, config_.delay_ms + config_.jitter_ms * (2.0 * j - 1.0));
    d.latency_ns = static_cast<std::int64_t>(ms * 1e6);
  }
  return d;
}

std::string to_string(const NetemStats& s) {
  char b[400];
  auto f = [](const DirectionStats& d) {
    char x[120];
    std::snprintf(x, sizeof(x), "%llu in, %llu out, %llu dropped, %llu reordered",
                  static_cast<unsigned long long>(d.in), static_cast<unsigned long long>(d.out),
                  static_cast<unsigned long long>(d.dropped),
                  static_cast<unsigned long long>(d.reordered));
    return std::string(x);
  };
  std::snprintf(b, sizeof(b), "requests: %s\nreplies: %s\ntelemetry: %s\nsessions: %llu\n",
                f(s.requests).c_str(), f(s.replies).c_str(), f(s.telemetry).c_str(),
                static_cast<unsigned long long>(s.sessions));
  return b;
}

namespace {

struct Msg {
  std::string session;              // client routing id (requests / replies)
  std::vector<std::string> frames;  // payload frames (after the routing id)
};

struct Session {
  std::unique_ptr<zmq::socket_t> dealer;
  std::int64_t last_ns = 0;
};

std::vector<std::string> recv_multipart(zmq::socket_t& s) {
  std::vector<std::string> parts;
  while (true) {
    zmq::message_t m;
    if (!s.recv(m, zmq::recv_flags::dontwait)) break;
    parts.push_back(m.to_string());
    if (!m.more()) break;
  }
  return parts;
}

void send_multipart(zmq::socket_t& s, const std::vector<std::string>& parts) {
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const auto flags = zmq::send_flags::dontwait |
                       (i + 1 < parts.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    (void)s.send(zmq::buffer(parts[i]), flags);
  }
}

}  // namespace

Result<NetemStats> run_proxy(const NetemOptions& o, const std::atomic<bool>& stop) {
  for (const auto* c : {&o.requests, &o.replies, &o.telemetry}) {
    if (auto v = validate(*c); !v) return std::unexpected(v.error());
  }
  auto front = proto::operator_endpoints(o.listen);
  if (!front) return std::unexpected(front.error());
  auto back = proto::operator_endpoints(o.connect);
  if (!back) return std::unexpected(back.error());
  if (o.listen == o.connect) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--listen and --connect are both " + o.listen +
                          "; sai-netem listens where clients connect and connects to sai-host's "
                          "--listen, so they must differ");
  }
  zmq::context_t ctx{1};
  zmq::socket_t router{ctx, zmq::socket_type::router};
  zmq::socket_t pub{ctx, zmq::socket_type::pub};
  zmq::socket_t sub{ctx, zmq::socket_type::sub};
  try {
    for (auto* s : {&router, &pub, &sub}) s->set(zmq::sockopt::linger, 0);
    router.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(1 << 20));
    sub.set(zmq::sockopt::subscribe, "");
    router.bind(front->first);
    pub.bind(front->second);
    sub.connect(back->second);
  } catch (const zmq::error_t& e) {
    return make_error(ErrorCode::kIo, "sai-netem: cannot bind " + front->first + " / " +
                                          front->second + ": " + e.what() +
                                          "; is something else listening there? choose another "
                                          "--listen");
  }
  Impairment req(o.requests, o.seed), rep(o.replies, o.seed + 1), tel(o.telemetry, o.seed + 2);
  DelayQueue<Msg> to_host, to_client, to_pub;
  std::map<std::string, Session> sessions;
  NetemStats st;

  auto schedule = [](Impairment& imp, DelayQueue<Msg>& q, DirectionStats& ds, Msg m,
                     std::int64_t now) {
    ++ds.in;
    const Decision d = imp.decide();
    if (d.drop) {
      ++ds.dropped;
      return;
    }
    if (d.reordered) ++ds.reordered;
    // A reordered message is due now: it overtakes everything still queued.
    q.push(d.reordered ? now - 1 : now + d.latency_ns, std::move(m));
  };

  std::vector<zmq::pollitem_t> items;
  std::vector<std::string> ids;
  while (!stop.load()) {
    items.clear();
    ids.clear();
    items.push_back({static_cast<void*>(router), 0, ZMQ_POLLIN, 0});
    items.push_back({static_cast<void*>(sub), 0, ZMQ_POLLIN, 0});
    for (auto& [id, s] : sessions) {
      items.push_back({static_cast<void*>(*s.dealer), 0, ZMQ_POLLIN, 0});
      ids.push_back(id);
    }
    std::int64_t now = realtime::monotonic_ns();
    const std::int64_t due =
        std::min({to_host.next_due(), to_client.next_due(), to_pub.next_due()});
    const std::int64_t wait_ms = std::clamp<std::int64_t>((due - now) / 1000000, 0, 10);
    try {
      zmq::poll(items.data(), items.size(), std::chrono::milliseconds(wait_ms));
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      return make_error(ErrorCode::kIo, std::string("sai-netem: poll: ") + e.what());
    }
    now = realtime::monotonic_ns();
    if (items[0].revents & ZMQ_POLLIN) {
      for (int n = 0; n < 1000; ++n) {
        auto parts = recv_multipart(router);
        if (parts.size() < 2) break;
        Msg m;
        m.session = parts[0];
        m.frames.assign(parts.begin() + 1, parts.end());
        if (sessions.find(m.session) == sessions.end()) {
          if (static_cast<int>(sessions.size()) >= o.max_sessions) {
            auto victim = std::min_element(
                sessions.begin(), sessions.end(),
                [](const auto& a, const auto& b) { return a.second.last_ns < b.second.last_ns; });
            sessions.erase(victim);
          }
          Session s;
          s.dealer = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::dealer);
          s.dealer->set(zmq::sockopt::linger, 0);
          s.dealer->set(zmq::sockopt::sndhwm, 100000);
          s.dealer->set(zmq::sockopt::rcvhwm, 100000);
          s.dealer->connect(back->first);
          sessions.emplace(m.session, std::move(s));
          ++st.sessions;
        }
        sessions[m.session].last_ns = now;
        schedule(req, to_host, st.requests, std::move(m), now);
      }
    }
    if (items[1].revents & ZMQ_POLLIN) {
      for (int n = 0; n < 1000; ++n) {
        auto parts = recv_multipart(sub);
        if (parts.empty()) break;
        schedule(tel, to_pub, st.telemetry, Msg{"", std::move(parts)}, now);
      }
    }
    for (std::size_t k = 2; k < items.size(); ++k) {
      if (!(items[k].revents & ZMQ_POLLIN)) continue;
      auto it = sessions.find(ids[k - 2]);
      if (it == sessions.end()) continue;
      for (int n = 0; n < 1000; ++n) {
        auto parts = recv_multipart(*it->second.dealer);
        if (parts.empty()) break;
        schedule(rep, to_client, st.replies, Msg{it->first, std::move(parts)}, now);
      }
    }
    // Release what is due.
    now = realtime::monotonic_ns();
    while (to_host.ready(now)) {
      Msg m = to_host.pop();
      auto it = sessions.find(m.session);
      if (it == sessions.end()) continue;  // session evicted meanwhile
      send_multipart(*it->second.dealer, m.frames);
      ++st.requests.out;
    }
    while (to_client.ready(now)) {
      Msg m = to_client.pop();
      std::vector<std::string> parts{m.session};
      parts.insert(parts.end(), m.frames.begin(), m.frames.end());
      send_multipart(router, parts);
      ++st.replies.out;
    }
    while (to_pub.ready(now)) {
      send_multipart(pub, to_pub.pop().frames);
      ++st.telemetry.out;
    }
  }
  return st;
}

}  // namespace sai::netem
