#include "host/gateway/gateway.hpp"

#include <map>
#include <set>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "host/gateway/gateway_core.hpp"
#include "host/record/replay.hpp"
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
  std::map<std::string, v1::Role> allowlist;  // Z85 public key -> the highest role it may take
  std::vector<std::string> warnings;
  std::uint64_t rt_seq = 0;
  GatewayStats stats;
  std::map<std::string, bool> delimited;       // per client id: REQ-style empty delimiter frame
  std::unique_ptr<record::Recorder> recorder;  // issue 19: never blocks this thread
  record::Replayer replayer;
  std::unique_ptr<foxglove::FoxgloveServer> fox;  // issue 19 §2: never blocks this thread

  static std::int64_t wall_ns() {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  }
  void record_request(const std::string& id, const void* data, std::size_t size,
                      const v1::Frame& reply) {
    if (!recorder->recording()) return;
    const ClientRecord* c = core.client(id);
    (void)recorder->offer_request(id, c != nullptr ? c->name : "", data, size, reply, wall_ns());
  }
  // RecordControl / Replay, after GatewayCore's session and role checks.
  v1::Frame control(const v1::Frame& f) {
    v1::Frame r;
    auto fail = [&](v1::Error::Code code, const std::string& msg) {
      *r.mutable_error() = proto::wire_error(code, msg);
      return r;
    };
    if (f.has_replay()) {
      if (f.replay().stop()) {
        replayer.stop();
        r.mutable_ok()->set_detail("replay stopped");
        return r;
      }
      const double speed = f.replay().speed() == 0.0 ? 1.0 : f.replay().speed();
      if (auto s = replayer.start(f.replay().path(), speed); !s) {
        return fail(v1::Error::OUT_OF_RANGE, "replay: " + s.error().message);
      }
      r.mutable_ok()->set_detail("replaying " + f.replay().path() + " at speed " +
                                 std::to_string(speed));
      return r;
    }
    const auto& rc = f.record_control();
    switch (rc.action()) {
      case v1::RecordControl::START: {
        if (rc.path().empty())
          return fail(v1::Error::OUT_OF_RANGE, "record start: give the .mcap path");
        if (auto s = recorder->start(rc.path()); !s) {
          return fail(v1::Error::OUT_OF_RANGE, "record start: " + s.error().message);
        }
        *r.mutable_record_status() = recorder->status();
        return r;
      }
      case v1::RecordControl::STOP: {
        if (!recorder->recording()) {
          return fail(v1::Error::OUT_OF_RANGE, "record stop: not recording");
        }
        *r.mutable_record_status() = recorder->stop();
        return r;
      }
      case v1::RecordControl::STATUS:
        *r.mutable_record_status() = recorder->status();
        return r;
      default:
        return fail(v1::Error::OUT_OF_RANGE, "record_control.action must be START, STOP or STATUS");
    }
  }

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
    if (delim) {
      router.send(zmq::str_buffer(""), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    }
    (void)router.send(zmq::buffer(out), zmq::send_flags::dontwait);
  }

  // The credentials the transport established for a request (its first part carries the ZAP
  // User-Id with CURVE on).
  PeerCredentials peer_of(const zmq::message_t& m) const {
    PeerCredentials p;
    if (options.insecure) return p;  // no authentication: any role (local development)
    const char* uid = zmq_msg_gets(const_cast<zmq_msg_t*>(m.handle()), "User-Id");
    p.user_id = uid != nullptr ? uid : "";
    const auto it = allowlist.find(p.user_id);
    p.max_role = it != allowlist.end() ? it->second : v1::ROLE_OBSERVER;
    return p;
  }

  Impl(GatewayOptions o, const robot::RobotModel& m)
      : options(std::move(o)), core(options.config, m) {}

  void send_rt(v1::Frame& f) {
    if (f.has_obstacles()) {  // accepted obstacles: the 3-D scene live and in recordings
      if (fox) fox->publish(f, wall_ns());
      if (recorder->recording()) (void)recorder->offer_frame(f, wall_ns());
    }
    proto::stamp(f, proto::kHostSource, ++rt_seq);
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
        if (allowlist.contains(z85)) {
          status = "200";
          text = "OK";
          user = z85;
        }
      }
      if (status == "200")
        ++stats.zap_allowed;
      else
        ++stats.zap_denied;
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
  if (options.config.rt.empty()) options.config.rt = proto::default_rt_endpoint();
  auto rt = proto::rt_endpoints(options.config.rt);
  if (!rt) return std::unexpected(rt.error());
  if (options.insecure && !proto::is_loopback(options.config.listen)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--insecure with --listen " + options.config.listen +
                          ": without authentication sai-host only listens on loopback "
                          "(tcp://127.0.0.1:PORT) or ipc://; drop --insecure and use --keys DIR "
                          "to serve other machines");
  }
  if (!proto::is_loopback(options.config.rt) && options.rt_keys_dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--rt " + options.config.rt +
                          " is not loopback: commands to sai-rt over the network need CURVE "
                          "(--rt-keys DIR with DIR/host.key and DIR/rt.pub; sai-rt --rt-keys "
                          "with rt.key and host.pub), or use the default ipc:// link");
  }
  std::string rt_secret, rt_public, rt_server;
  if (!options.rt_keys_dir.empty()) {
    auto sec = proto::read_curve_secret_key(options.rt_keys_dir / "host.key");
    if (!sec) return make_error(sec.error().code, "--rt-keys: " + sec.error().message);
    auto pub = proto::curve_public_of(*sec);
    if (!pub) return make_error(pub.error().code, "--rt-keys: host.key: " + pub.error().message);
    auto srv = proto::read_curve_key(options.rt_keys_dir / "rt.pub");
    if (!srv) return make_error(srv.error().code, "--rt-keys: " + srv.error().message);
    rt_secret = *sec;
    rt_public = *pub;
    rt_server = *srv;
  }
  std::string server_secret;
  std::map<std::string, v1::Role> allow;
  std::vector<std::string> warnings;
  if (!options.insecure) {
    auto sec = proto::read_curve_secret_key(options.keys_dir / "server.key");
    if (!sec && sec.error().code == ErrorCode::kPermission) return std::unexpected(sec.error());
    if (!sec) {
      return make_error(
          ErrorCode::kNotFound,
          sec.error().message + "; authentication is on by default: create " +
              (options.keys_dir / "server").string() + ".{key,pub} with `saictl keygen " +
              (options.keys_dir / "server").string() + "` and put client .pub files in " +
              (options.keys_dir / "clients/operators").string() + "/ or " +
              (options.keys_dir / "clients/observers").string() +
              "/, or pass --insecure for local development");
    }
    server_secret = *sec;
    const auto clients = options.keys_dir / "clients";
    std::error_code ec;
    bool any_dir = false;
    // Observers first, so that a key listed as both is caught below.
    for (const auto& [sub, role] :
         {std::pair{"observers", v1::ROLE_OBSERVER}, std::pair{"operators", v1::ROLE_OPERATOR}}) {
      const auto dir = clients / sub;
      if (!std::filesystem::is_directory(dir, ec)) continue;
      any_dir = true;
      auto keys = proto::read_public_keys(dir);
      if (!keys) return std::unexpected(keys.error());
      for (const auto& k : *keys) {
        if (allow.contains(k) && allow[k] != role) {
          return make_error(ErrorCode::kInvalidArgument,
                            "client key " + k + " is in both " + (clients / "observers").string() +
                                " and " + (clients / "operators").string() +
                                "; a key has one role: remove one of the two .pub files");
        }
        allow[k] = role;
      }
    }
    // The old flat folder: still admitted, as observers only.
    if (std::filesystem::is_directory(clients, ec)) {
      auto flat = proto::read_public_keys(clients);
      if (!flat) return std::unexpected(flat.error());
      if (!flat->empty()) {
        any_dir = true;
        warnings.push_back(std::to_string(flat->size()) + " client key(s) in the old flat " +
                           clients.string() +
                           "/*.pub are admitted as OBSERVERS only; move operators' keys to " +
                           (clients / "operators").string() + "/ and the others to " +
                           (clients / "observers").string() + "/");
      }
      for (const auto& k : *flat) allow.try_emplace(k, v1::ROLE_OBSERVER);
    }
    if (!any_dir) {
      return make_error(ErrorCode::kNotFound,
                        "no client allowlist: create " + (clients / "operators").string() +
                            "/ (keys that may operate) and/or " + (clients / "observers").string() +
                            "/ (watch only) with the clients' .pub files (`saictl keygen " +
                            (clients / "operators" / "NAME").string() + "`)");
    }
  }
  std::unique_ptr<SharedMode> shared;
  if (options.shared) {
    SharedModeOptions so = *options.shared;
    so.config = options.config.shared;
    auto sm = SharedMode::create(so);
    if (!sm) return std::unexpected(sm.error());
    shared = std::move(*sm);
  }
  options.recording.robot_name = model.name;
  options.recording.arms.clear();
  options.recording.model = std::make_shared<const robot::RobotModel>(model);
  for (const auto& a : model.arms) options.recording.arms.push_back(a.name);
  auto impl = std::make_unique<Impl>(std::move(options), model);
  if (shared) impl->core.enable_shared(std::move(shared));
  auto pour = pour::PourService::create(model);  // PourRequest (issue 16 §3)
  if (!pour) return std::unexpected(pour.error());
  impl->core.enable_pour(std::move(*pour));
  impl->recorder = std::make_unique<record::Recorder>(impl->options.recording);
  impl->core.set_control_handler([p = impl.get()](const v1::Frame& f) { return p->control(f); });
  if (impl->options.foxglove) {
    auto fx = foxglove::FoxgloveServer::start(*impl->options.foxglove, model);
    if (!fx) return std::unexpected(fx.error());
    impl->fox = std::move(*fx);
  }
  if (!impl->options.record_dir.empty()) {
    if (auto r = impl->recorder->start_directory(impl->options.record_dir); !r) {
      return std::unexpected(r.error());
    }
  }
  impl->ops = *ops;
  impl->rt = *rt;
  impl->allowlist = std::move(allow);
  impl->warnings = std::move(warnings);
  for (const auto& [k, r] : impl->allowlist) {
    ++(r == v1::ROLE_OPERATOR ? impl->stats.operator_keys : impl->stats.observer_keys);
  }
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
    im.rt_sub.set(zmq::sockopt::maxmsgsize, proto::kRtLinkMaxMessageBytes * 16);
    if (!rt_secret.empty()) {
      for (auto* s : {&im.rt_pub, &im.rt_sub}) {
        s->set(zmq::sockopt::curve_serverkey, rt_server);
        s->set(zmq::sockopt::curve_secretkey, rt_secret);
        s->set(zmq::sockopt::curve_publickey, rt_public);
      }
    }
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
         " / " + im.rt.second + (im.options.rt_keys_dir.empty() ? "" : " (CURVE)") +
         (im.options.insecure
              ? ", INSECURE (no authentication)"
              : ", CURVE with " + std::to_string(im.stats.operator_keys) + " operator and " +
                    std::to_string(im.stats.observer_keys) + " observer key(s)") +
         (sh != nullptr ? ", shared mode with " + std::to_string(sh->arbitrator().models().size()) +
                              " skills (" + std::string(skill::to_string(sh->policy())) + ")"
                        : "") +
         (im.fox ? ", Foxglove WebSocket ws://" + im.options.foxglove->address + ":" +
                       std::to_string(im.fox->port())
                 : "");
}

std::uint16_t Gateway::foxglove_port() const { return impl_->fox ? impl_->fox->port() : 0; }

const std::vector<std::string>& Gateway::warnings() const { return impl_->warnings; }

GatewayStats Gateway::stats() const {
  auto s = impl_->stats;
  s.malformed = impl_->core.malformed();
  s.lease_expiries = impl_->core.lease_expiries();
  return s;
}

void Gateway::run(const std::atomic<bool>& stop) {
  auto& im = *impl_;
  std::vector<v1::Frame> to_rt, to_ops;
  const auto hb_period = [&] {
    return static_cast<std::int64_t>(1e9 / im.core.config().heartbeat_hz);
  };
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
        const PeerCredentials peer = im.peer_of(payload);
        if (parts.size() > (delimited ? 3u : 2u)) {
          reply = im.core.on_request(id, peer, "", 0, now, to_rt);  // multipart: malformed
        } else {
          reply = im.core.on_request(id, peer, payload.data(), payload.size(), now, to_rt);
        }
        if (reply.has_error()) ++im.stats.errors;
        im.record_request(id, payload.data(), payload.size(), reply);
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
        if (im.recorder->recording()) (void)im.recorder->offer_frame(*f, Impl::wall_ns());
        // While a recording is replayed, observers see the replay instead.
        if (!im.replayer.active()) {
          (void)im.pub.send(m, zmq::send_flags::dontwait);
          if (im.fox) im.fox->publish(*f, Impl::wall_ns());
        }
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
      im.record_request(id, nullptr, 0, f);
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
    const std::size_t own = to_ops.size();
    im.replayer.due(now, to_ops);
    for (std::size_t k = 0; k < to_ops.size(); ++k) {
      auto& f = to_ops[k];
      proto::stamp(f, "sai-host", 0);
      if (k < own && im.recorder->recording()) (void)im.recorder->offer_frame(f, Impl::wall_ns());
      if (im.fox) im.fox->publish(f, Impl::wall_ns());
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
