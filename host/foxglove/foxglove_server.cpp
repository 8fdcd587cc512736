#include "host/foxglove/foxglove_server.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/core/detail/base64.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "host/foxglove/scene.hpp"
#include "host/net/beast_listener.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::host::foxglove {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";

std::string schema_b64(const google::protobuf::Descriptor* d) {
  const std::string bin = descriptor_set(d);
  std::string out(beast::detail::base64::encoded_size(bin.size()), '\0');
  out.resize(beast::detail::base64::encode(out.data(), bin.data(), bin.size()));
  return out;
}

struct Channel {
  std::uint32_t id = 0;
  std::string topic, schema_name, schema;
};

struct Session;

}  // namespace

struct FoxgloveServer::Impl {
  FoxgloveOptions options;
  robot::RobotModel model;
  host::net::BeastListener server;  // io thread, acceptor, shutdown
  net::io_context& io = server.io();
  net::steady_timer timer{io};
  std::set<std::shared_ptr<Session>> sessions;
  std::vector<Channel> channels;
  std::map<std::string, std::uint32_t> channel_of;  // topic -> id
  std::string server_info, advertise;
  std::mutex mu;
  struct Item {
    v1::Frame frame;
    std::int64_t log_ns = 0;
  };
  std::deque<Item> queue;
  std::atomic<std::uint64_t> clients{0}, sent{0}, dropped_ingest{0}, dropped_client{0};
  std::unique_ptr<SceneBuilder> scene;
  std::int64_t last_scene_ns = 0;

  void tick();
  void broadcast(const std::string& topic, std::int64_t log_ns, const std::string& payload);
};

namespace {

struct Session : std::enable_shared_from_this<Session> {
  FoxgloveServer::Impl& im;
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buf;
  http::request<http::string_body> req;
  std::deque<std::pair<bool, std::string>> out;  // (text, bytes)
  bool writing = false;
  bool closed = false;
  std::map<std::uint32_t, std::uint32_t> subs;  // subscription id -> channel id

  Session(FoxgloveServer::Impl& i, tcp::socket s) : im(i), ws(std::move(s)) {}

  void start() {
    auto self = shared_from_this();
    http::async_read(ws.next_layer(), buf, req, [self](beast::error_code ec, std::size_t) {
      if (ec) return;
      self->on_http();
    });
  }
  void on_http() {
    const auto offered = std::string(req[http::field::sec_websocket_protocol]);
    if (!websocket::is_upgrade(req) || offered.find(kSubprotocol) == std::string::npos) {
      beast::error_code ec;
      ws.next_layer().socket().close(ec);  // not a Foxglove WebSocket client
      return;
    }
    ws.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, kSubprotocol);
      res.set(http::field::server, "sai-host");
    }));
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    auto self = shared_from_this();
    ws.async_accept(req, [self](beast::error_code ec) {
      if (ec) return;
      self->im.sessions.insert(self);
      self->im.clients.store(self->im.sessions.size());
      self->send(true, self->im.server_info);
      self->send(true, self->im.advertise);
      self->read();
    });
  }
  void close() {
    if (closed) return;
    closed = true;
    im.sessions.erase(shared_from_this());
    im.clients.store(im.sessions.size());
    beast::error_code ec;
    ws.next_layer().socket().close(ec);
  }
  void read() {
    auto self = shared_from_this();
    ws.async_read(buf, [self](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close();
        return;
      }
      if (self->ws.got_text()) self->handle(beast::buffers_to_string(self->buf.data()));
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  void status(int level, const std::string& msg) {
    send(true, json{{"op", "status"}, {"level", level}, {"message", msg}}.dump());
  }
  void handle(const std::string& text) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      status(2, "not a JSON object with an \"op\"");
      return;
    }
    const std::string op = j["op"];
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const auto& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
            !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
          status(2, "subscribe: each subscription needs unsigned id and channelId");
          continue;
        }
        const auto id = s["id"].get<std::uint32_t>();
        const auto ch = s["channelId"].get<std::uint32_t>();
        if (ch == 0 || ch > im.channels.size()) {
          status(2, "subscribe: unknown channelId " + std::to_string(ch));
        } else if (subs.contains(id)) {
          status(2, "subscribe: subscription id " + std::to_string(id) + " is in use");
        } else {
          subs[id] = ch;
        }
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") &&
               j["subscriptionIds"].is_array()) {
      for (const auto& id : j["subscriptionIds"]) {
        if (id.is_number_unsigned()) subs.erase(id.get<std::uint32_t>());
      }
    } else {
      status(1, "op '" + op + "' is not supported by sai-host (subscribe, unsubscribe)");
    }
  }
  void send(bool text, std::string bytes) {
    if (closed) return;
    if (out.size() >= im.options.client_queue) {
      im.dropped_client.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    out.emplace_back(text, std::move(bytes));
    if (!writing) write_next();
  }
  void write_next() {
    writing = true;
    ws.text(out.front().first);
    auto self = shared_from_this();
    ws.async_write(net::buffer(out.front().second), [self](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close();
        return;
      }
      if (!self->out.front().first) self->im.sent.fetch_add(1, std::memory_order_relaxed);
      self->out.pop_front();
      if (self->out.empty())
        self->writing = false;
      else
        self->write_next();
    });
  }
};

}  // namespace

void FoxgloveServer::Impl::broadcast(const std::string& topic, std::int64_t log_ns,
                                     const std::string& payload) {
  const auto it = channel_of.find(topic);
  if (it == channel_of.end()) return;
  for (const auto& s : std::vector<std::shared_ptr<Session>>(sessions.begin(), sessions.end())) {
    for (const auto& [sub, ch] : s->subs) {
      if (ch != it->second) continue;
      std::string m;
      m.reserve(13 + payload.size());
      m.push_back('\x01');
      for (int i = 0; i < 4; ++i) m.push_back(static_cast<char>((sub >> (8 * i)) & 0xFF));
      const auto t = static_cast<std::uint64_t>(log_ns);
      for (int i = 0; i < 8; ++i) m.push_back(static_cast<char>((t >> (8 * i)) & 0xFF));
      m += payload;
      s->send(false, std::move(m));
    }
  }
}

void FoxgloveServer::Impl::tick() {
  std::deque<Item> batch;
  {
    std::lock_guard lk(mu);
    batch.swap(queue);
  }
  const auto period = static_cast<std::int64_t>(1e9 / std::max(0.1, options.scene_rate_hz));
  for (const auto& it : batch) {
    const auto& f = it.frame;
    if (f.has_obstacles()) {
      scene->set_obstacles(f.obstacles());
      last_scene_ns = 0;  // show it with the next state
      continue;
    }
    if (f.has_plan_horizon()) scene->set_horizon(f.plan_horizon(), it.log_ns);
    const auto* field = v1::Frame::descriptor()->FindFieldByNumber(static_cast<int>(f.body_case()));
    if (field == nullptr || field->message_type() == nullptr) continue;
    if (!sessions.empty()) {
      broadcast("/sai/" + field->name(), it.log_ns,
                f.GetReflection()->GetMessage(f, field).SerializeAsString());
    }
    if (f.has_robot_state() && !sessions.empty() && it.log_ns - last_scene_ns >= period) {
      last_scene_ns = it.log_ns;
      ::foxglove::FrameTransforms tf;
      ::foxglove::SceneUpdate su;
      if (scene->build(f.robot_state(), it.log_ns, tf, su)) {
        broadcast("/tf", it.log_ns, tf.SerializeAsString());
        broadcast("/sai/scene", it.log_ns, su.SerializeAsString());
      }
    }
  }
  timer.expires_after(std::chrono::milliseconds(5));
  timer.async_wait([this](beast::error_code ec) {
    if (!ec) tick();
  });
}

FoxgloveServer::FoxgloveServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Result<std::unique_ptr<FoxgloveServer>> FoxgloveServer::start(const FoxgloveOptions& options,
                                                              const robot::RobotModel& model) {
  auto im = std::make_unique<Impl>();
  im->options = options;
  im->model = model;
  im->scene = std::make_unique<SceneBuilder>(model);
  const std::vector<std::pair<std::string, const google::protobuf::Descriptor*>> chans{
      {"/sai/robot_state", v1::RobotState::descriptor()},
      {"/sai/timing", v1::TimingStats::descriptor()},
      {"/sai/skill_status", v1::SkillStatus::descriptor()},
      {"/sai/plan_horizon", v1::PlanHorizon::descriptor()},
      {"/sai/pour_status", v1::PourStatus::descriptor()},
      {"/tf", ::foxglove::FrameTransforms::descriptor()},
      {"/sai/scene", ::foxglove::SceneUpdate::descriptor()}};
  json adv{{"op", "advertise"}, {"channels", json::array()}};
  for (const auto& [topic, d] : chans) {
    Channel c;
    c.id = static_cast<std::uint32_t>(im->channels.size() + 1);
    c.topic = topic;
    c.schema_name = d->full_name();
    c.schema = schema_b64(d);
    adv["channels"].push_back({{"id", c.id},
                               {"topic", c.topic},
                               {"encoding", "protobuf"},
                               {"schemaName", c.schema_name},
                               {"schema", c.schema},
                               {"schemaEncoding", "protobuf"}});
    im->channel_of[topic] = c.id;
    im->channels.push_back(std::move(c));
  }
  im->advertise = adv.dump();
  im->server_info = json{{"op", "serverInfo"},
                         {"name", "sai-host (" + model.name + ")"},
                         {"capabilities", json::array()},
                         {"supportedEncodings", json::array()},
                         {"metadata", {{"robot", model.name}}},
                         {"sessionId", std::to_string(realtime::monotonic_ns())}}
                        .dump();
  if (auto listening = im->server.listen(options.address, options.port, "Foxglove WebSocket server",
                                         "--foxglove");
      !listening) {
    return std::unexpected(listening.error());
  }
  auto* p = im.get();
  p->server.accept([p](tcp::socket s) { std::make_shared<Session>(*p, std::move(s))->start(); });
  p->tick();
  p->server.start("sai-foxglove");
  return std::unique_ptr<FoxgloveServer>(new FoxgloveServer(std::move(im)));
}

FoxgloveServer::~FoxgloveServer() {
  auto* p = impl_.get();
  p->server.stop([p] {
    p->timer.cancel();
    for (const auto& s :
         std::vector<std::shared_ptr<Session>>(p->sessions.begin(), p->sessions.end())) {
      s->close();
    }
  });
}

std::uint16_t FoxgloveServer::port() const { return impl_->server.port(); }

void FoxgloveServer::publish(const v1::Frame& f, std::int64_t log_time_ns) {
  auto& im = *impl_;
  std::lock_guard lk(im.mu);
  if (im.queue.size() >= im.options.queue_capacity) {
    im.dropped_ingest.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  im.queue.push_back({f, log_time_ns});
}

FoxgloveStats FoxgloveServer::stats() const {
  const auto& im = *impl_;
  return {im.clients.load(), im.sent.load(), im.dropped_ingest.load(), im.dropped_client.load()};
}

}  // namespace sai::host::foxglove
