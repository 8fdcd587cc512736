#include "host/gateway/gateway.hpp"

#include <map>
#include <set>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "host/gateway/gateway_core.hpp"
#include "proto/codec.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::host {

struct Gateway::Impl {
  GatewayOptions options;
  GatewayCore core;
  proto::EndpointPair ops;
  proto::EndpointPair rt;
  zmq::context_t ctx{1};
  zmq::socket_t zap{ctx, zmq::socket_type::rep};
  zmq::socket_t router{ctx, zmq::socket_type::router};
  zmq::socket_t pub{ctx, zmq::socket_type::pub};
  zmq::socket_t rt_pub{ctx, zmq::socket_type::pub};
  zmq::socket_t rt_sub{ctx, zmq::socket_type::sub};
  std::set<std::string> allowlist;  // Z85 public keys
  std::uint64_t rt_seq = 0;
  GatewayStats stats;
  std::map<std::string, bool> delimited;  // per client id: REQ-style empty delimiter frame

  void reply(const std::string& id, v1::Frame& f) {
    proto::stamp(f, "sai-host", 0);
    const std::string out = proto::encode(f);
    const auto d = delimited.find(id);
    try {
      im_send(id, d != delimited.end() && d->second, out);
    } catch (const zmq::error_t&) {
    }
  }
  void im_send(const std::string& id, bool delim, const std::string& out) {
    router.send(zmq::buffer(id), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    if (delim) router.send(zmq::str_buffer(""), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    (void)router.send(zmq::buffer(out), zmq::send_flags::dontwait);
  }

  Impl(GatewayOptions o, const robot::RobotModel& m) : options(std::move(o)), core(options.config, m) {}

  void send_rt(v1::Frame& f) {
    proto::stamp(f, "sai-host", ++rt_seq);
    const std::string s = proto::encode(f);
    try {
      (void)rt_pub.send(zmq::buffer(s), zmq::send_flags::dontwait);
      ++stats.to_rt;
    } catch (const zmq::error_t&) {
    }
  }

  // ZAP (RFC 27): admit CURVE clients whose public key is in the allowlist.
  void serve_zap() {
    std::vector<zmq::message_t> parts;
    while (true) {
      zmq::message_t m;
      if (!zap.recv(m, zmq::recv_flags::dontwait)) break;
      parts.clear();
      parts.push_back(std::move(m));
      while (parts.back().more()) {
        zmq::message_t p;
        if (!zap.recv(p, zmq::recv_flags::none)) break;
        parts.push_back(std::move(p));
      }
      std::string status = "400", text = "unknown key", user;
      if (parts.size() >= 7 && parts[5].to_string() == "CURVE" && parts[6].size() == 32) {
        char z85[41] = {};
        zmq_z85_encode(z85, static_cast<const std::uint8_t*>(parts[6].data()), 32);
        if (allowlist.count(z85) != 0) {
          status = "200";
          text = "OK";
          user = z85;
        }
      }
      if (status == "200") ++stats.zap_allowed; else ++stats.zap_denied;
      const std::string version = parts.size() > 0 ? parts[0].to_string() : "1.0";
      const std::string id = parts.size() > 1 ? parts[1].to_string() : "";
      zap.send(zmq::buffer(version), zmq::send_flags::sndmore);
      zap.send(zmq::buffer(id), zmq::send_flags::sndmore);
      zap.send(zmq::buffer(status), zmq::send_flags::sndmore);
      zap.send(zmq::buffer(text), zmq::send_flags::sndmore);
      zap.send(zmq::buffer(user), zmq::send_flags::sndmore);
      zap.send(zmq::str_buffer(""), zmq::send_flags::none);
    }
  }
};

Gateway::Gateway(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Gateway::~Gateway() = default;

Result<std::unique_ptr<Gateway>> Gateway::create(GatewayOptions options,
                                                 const robot::RobotModel& model) {
  if (auto ws = workspace_for(options.config, model.name); !ws) return std::unexpected(ws.error());
  auto ops = proto::operator_endpoints(options.config.listen);
  if (!ops) return std::unexpected(ops.error());
  auto rt = proto::rt_endpoints(options.config.rt);
  if (!rt) return std::unexpected(rt.error());
  std::string server_secret;
  std::set<std::string> allow;
  if (!options.insecure) {
    auto sec = proto::read_curve_key(options.keys_dir / "server.key");
    if (!sec) {
      return make_error(ErrorCode::kNotFound,
                        sec.error().message + "; authentication is on by default: create " +
                            (options.keys_dir / "server").string() +
                            ".{key,pub} with `saictl keygen " +
                            (options.keys_dir / "server").string() +
                            "` and put client .pub files in " +
                            (options.keys_dir / "clients").string() +
                            "/, or pass --insecure for local development");
    }
    server_secret = *sec;
    auto keys = proto::read_public_keys(options.keys_dir / "clients");
    if (!keys) return std::unexpected(keys.error());
    allow.insert(keys->begin(), keys->end());
  }
  std::unique_ptr<SharedMode> shared;
  if (options.shared) {
    SharedModeOptions so = *options.shared;
    so.config = options.config.shared;
    auto sm = SharedMode::create(so);
    if (!sm) return std::unexpected(sm.error());
    shared = std::move(*sm);
  }
  auto impl = std::make_unique<Impl>(std::move(options), model);
  if (shared) impl->core.enable_shared(std::move(shared));
  impl->ops = *ops;
  impl->rt = *rt;
  impl->allowlist = std::move(allow);
  auto& im = *impl;
  try {
    if (!im.options.insecure) {
      im.zap.bind("inproc://zeromq.zap.01");
      for (auto* s : {&im.router, &im.pub}) {
        s->set(zmq::sockopt::curve_server, 1);
        s->set(zmq::sockopt::curve_secretkey, server_secret);
        s->set(zmq::sockopt::zap_domain, "sai");
      }
    }
    im.router.set(zmq::sockopt::linger, 0);
    im.router.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(1 << 20));
    im.router.set(zmq::sockopt::sndhwm, 10000);
    im.router.set(zmq::sockopt::rcvhwm, 10000);
    im.pub.set(zmq::sockopt::linger, 0);
    im.rt_pub.set(zmq::sockopt::linger, 0);
    im.rt_pub.set(zmq::sockopt::sndhwm, 10000);
    im.rt_sub.set(zmq::sockopt::linger, 0);
    im.rt_sub.set(zmq::sockopt::subscribe, "");
    im.router.bind(im.ops.first);
    im.pub.bind(im.ops.second);
    im.rt_pub.connect(im.rt.first);
    im.rt_sub.connect(im.rt.second);
  } catch (const zmq::error_t& e) {
    return make_error(ErrorCode::kIo, "sai-host: cannot bind " + im.ops.first + " / " +
                                          im.ops.second + " or connect " + im.rt.first + ": " +
                                          e.what() + "; choose another --listen / --rt");
  }
  return std::unique_ptr<Gateway>(new Gateway(std::move(impl)));
}

std::string Gateway::describe() const {
  const auto& im = *impl_;
  const auto* sh = im.core.shared();
  return "requests " + im.ops.first + ", telemetry " + im.ops.second + ", sai-rt " + im.rt.first +
         " / " + im.rt.second +
         (im.options.insecure ? ", INSECURE (no authentication)"
                              : ", CURVE with " + std::to_string(im.allowlist.size()) +
                                    " allowed client key(s)") +
         (sh != nullptr ? ", shared mode with " + std::to_string(sh->arbitrator().models().size()) +
                              " skills (" + std::string(skill::to_string(sh->policy())) + ")"
                        : "");
}

GatewayStats Gateway::stats() const {
  auto s = impl_->stats;
  s.malformed = impl_->core.malformed();
  s.lease_expiries = impl_->core.lease_expiries();
  return s;
}

void Gateway::run(const std::atomic<bool>& stop) {
  auto& im = *impl_;
  std::vector<v1::Frame> to_rt, to_ops;
  const auto hb_period = [&] { return static_cast<std::int64_t>(1e9 / im.core.config().heartbeat_hz); };
  std::int64_t next_hb = realtime::monotonic_ns();
  std::vector<zmq::message_t> parts;
  std::vector<std::pair<std::string, v1::Frame>> deferred;
  while (!stop.load()) {
    zmq::pollitem_t items[] = {{static_cast<void*>(im.router), 0, ZMQ_POLLIN, 0},
                               {static_cast<void*>(im.rt_sub), 0, ZMQ_POLLIN, 0},
                               {static_cast<void*>(im.zap), 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, im.options.insecure ? 2 : 3, std::chrono::milliseconds(2));
      if (!im.options.insecure) im.serve_zap();
      // Requests: [identity, (empty,) payload].
      for (int n = 0; n < 1000; ++n) {
        zmq::message_t m;
        if (!im.router.recv(m, zmq::recv_flags::dontwait)) break;
        parts.clear();
        parts.push_back(std::move(m));
        while (parts.back().more()) {
          zmq::message_t p;
          if (!im.router.recv(p, zmq::recv_flags::none)) break;
          parts.push_back(std::move(p));
        }
        if (parts.size() < 2) continue;
        const bool delimited = parts.size() >= 3 && parts[1].size() == 0;
        const auto& payload = parts.back();
        const std::string id = parts[0].to_string();
        const std::int64_t now = realtime::monotonic_ns();
        ++im.stats.requests;
        v1::Frame reply;
        if (parts.size() > (delimited ? 3u : 2u)) {
          reply = im.core.on_request(id, "", 0, now, to_rt);  // multipart: malformed
        } else {
          reply = im.core.on_request(id, payload.data(), payload.size(), now, to_rt);
        }
        if (reply.has_error()) ++im.stats.errors;
        if (im.delimited.size() < 4096 || im.delimited.count(id) != 0) im.delimited[id] = delimited;
        // A reply with no body is deferred (e-stop: sent once sai-rt shows the latch).
        if (reply.body_case() != v1::Frame::BODY_NOT_SET) im.reply(id, reply);
        for (auto& f : to_rt) im.send_rt(f);
        to_rt.clear();
      }
      // Telemetry from sai-rt: validated, then re-published unchanged.
      for (int n = 0; n < 1000; ++n) {
        zmq::message_t m;
        if (!im.rt_sub.recv(m, zmq::recv_flags::dontwait)) break;
        auto f = proto::decode(m.data(), m.size());
        if (!f) continue;
        ++im.stats.from_rt;
        im.core.on_rt_frame(*f, realtime::monotonic_ns());
        (void)im.pub.send(m, zmq::send_flags::dontwait);
      }
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      std::fprintf(stderr, "sai-host: zmq error: %s\n", e.what());
    }
    const std::int64_t now = realtime::monotonic_ns();
    im.core.tick(now, to_rt);
    deferred.clear();
    im.core.drain_replies(deferred);
    for (auto& [id, f] : deferred) {
      if (f.has_error()) ++im.stats.errors;
      im.reply(id, f);
    }
    if (now >= next_hb) {
      next_hb = now + hb_period();
      v1::Frame hb;
      hb.mutable_heartbeat();
      to_rt.push_back(hb);
    }
    for (auto& f : to_rt) im.send_rt(f);
    to_rt.clear();
    im.core.drain_telemetry(to_ops);
    for (auto& f : to_ops) {
      proto::stamp(f, "sai-host", 0);
      const std::string out = proto::encode(f);
      try {
        (void)im.pub.send(zmq::buffer(out), zmq::send_flags::dontwait);
      } catch (const zmq::error_t&) {
      }
    }
    to_ops.clear();
  }
}

}  // namespace sai::host
