#include "host/web/web_server.hpp"

#include <google/protobuf/util/json_util.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <ctime>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "host/foxglove/scene.hpp"
#include "host/net/beast_listener.hpp"
#include "proto/web_token.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::host::web {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;
namespace pbutil = google::protobuf::util;

namespace {

const std::string kClientPrefix("\0web#", 5);

std::int64_t unix_now_s() { return static_cast<std::int64_t>(std::time(nullptr)); }

std::string to_json(const google::protobuf::Message& m) {
  std::string out;
  pbutil::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  if (!pbutil::MessageToJsonString(m, &out, o).ok()) return "{}";
  return out;
}

const char* content_type(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// The file under `root` that URL path `target` names, or nullopt (outside it, odd characters).
std::optional<std::filesystem::path> resolve(const std::filesystem::path& root,
                                             std::string_view target) {
  const auto q = target.find('?');
  if (q != std::string_view::npos) target = target.substr(0, q);
  if (target.empty() || target.front() != '/') return std::nullopt;
  if (target == "/") target = "/index.html";
  for (char c : target) {
    if (c == '\\' || c == '%' || c == '\0' || static_cast<unsigned char>(c) < 0x20) {
      return std::nullopt;
    }
  }
  if (target.find("..") != std::string_view::npos || target.find("//") != std::string_view::npos) {
    return std::nullopt;
  }
  std::error_code ec;
  const auto file = std::filesystem::weakly_canonical(root / std::string(target.substr(1)), ec);
  if (ec) return std::nullopt;
  const auto r = root.string() + "/";
  if (file.string().compare(0, r.size(), r) != 0) return std::nullopt;
  if (!std::filesystem::is_regular_file(file, ec)) return std::nullopt;
  return file;
}

std::string query_param(std::string_view target, std::string_view name) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return "";
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const auto kv = rest.substr(0, amp);
    const auto eq = kv.find('=');
    if (eq != std::string_view::npos && kv.substr(0, eq) == name) {
      return std::string(kv.substr(eq + 1));
    }
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return "";
}

struct WsSession;

}  // namespace

struct WebServer::Impl {
  WebOptions options;
  robot::RobotModel model;
  host::net::BeastListener server;  // io thread, acceptor, shutdown
  net::io_context& io = server.io();
  net::steady_timer timer{io};
  std::map<std::string, std::shared_ptr<WsSession>> sessions;  // client id -> session
  std::uint64_t next_session = 0;
  std::mutex mu;  // queue and requests (gateway thread <-> server thread)
  std::deque<v1::Frame> queue;
  std::vector<WebRequest> requests;
  std::atomic<std::uint64_t> clients{0}, operators{0}, n_requests{0}, token_refused{0},
      dropped_ingest{0}, dropped_client{0}, http_requests{0};
  std::unique_ptr<foxglove::SceneBuilder> scene;
  std::optional<v1::Frame> latest_state;
  std::int64_t last_state_ns = 0;
  std::filesystem::path root;  // canonical

  void tick();
  void broadcast(const std::string& msg);  // telemetry: may be dropped for a slow browser
  json session_info() const;
};

namespace {

struct WsSession : std::enable_shared_from_this<WsSession> {
  WebServer::Impl& im;
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buf;
  std::deque<std::pair<bool, std::string>> out;  // (telemetry, text)
  std::size_t telemetry_queued = 0;
  bool writing = false;
  bool closed = false;
  std::string client;
  std::string observer_id;
  std::optional<proto::WebToken> token;  // a valid operator token
  std::string auth_error;
  http::request<http::string_body> upgrade;  // kept until the handshake completes

  WsSession(WebServer::Impl& i, tcp::socket s) : im(i), ws(std::move(s)) {}

  void start(http::request<http::string_body> req) {
    upgrade = std::move(req);
    client = kClientPrefix + std::to_string(++im.next_session);
    observer_id = "web-observer#" + std::to_string(im.next_session);
    const std::string t = query_param(std::string_view(upgrade.target()), "token");
    if (!t.empty()) {
      if (im.options.token_secret.empty()) {
        auth_error = "this sai-host has no operator tokens (no server key); observing only";
      } else if (auto v = proto::verify_web_token(im.options.token_secret, t, unix_now_s())) {
        token = *v;
      } else {
        auth_error = v.error().message;
      }
      if (!token) im.token_refused.fetch_add(1, std::memory_order_relaxed);
    }
    ws.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "sai-host"); }));
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws.read_message_max(im.options.max_message);
    auto self = shared_from_this();
    ws.async_accept(upgrade, [self](beast::error_code ec) {
      if (ec) return;
      self->im.sessions[self->client] = self;
      self->im.clients.store(self->im.sessions.size());
      if (self->token) self->im.operators.fetch_add(1);
      json s = self->im.session_info();
      s["type"] = "session";
      s["role"] = self->token ? "operator" : "observer";
      if (self->token) s["token_expires_s"] = self->token->expires_s;
      if (!self->auth_error.empty()) s["auth_error"] = self->auth_error;
      self->send(s.dump());
      self->read();
    });
  }
  void close() {
    if (closed) return;
    closed = true;
    if (token) im.operators.fetch_sub(1);
    im.sessions.erase(client);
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
      self->handle(beast::buffers_to_string(self->buf.data()));
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  void reply_error(std::uint64_t id, v1::Error::Code code, const std::string& msg) {
    v1::Frame f;
    *f.mutable_error() = proto::wire_error(code, msg);
    send(json{{"type", "reply"}, {"id", id}, {"frame", json::parse(to_json(f))}}.dump());
  }
  void handle(const std::string& text) {
    WebRequest r;
    r.client = client;
    const bool op = token && unix_now_s() < token->expires_s;
    r.may_operate = op;
    r.user_id = op ? "web:" + token->nonce : observer_id;
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("id") || !j["id"].is_number_unsigned() ||
        !j.contains("frame") || !j["frame"].is_object()) {
      r.error = "a request is the JSON object {\"id\": N (unsigned), \"frame\": {sai.v1.Frame}}";
      if (j.is_object() && j.contains("id") && j["id"].is_number_unsigned()) {
        r.id = j["id"].get<std::uint64_t>();
      }
    } else {
      r.id = j["id"].get<std::uint64_t>();
      v1::Frame f;
      pbutil::JsonParseOptions po;
      const auto st = pbutil::JsonStringToMessage(j["frame"].dump(), &f, po);
      if (!st.ok()) {
        r.error = "frame: not a sai.v1.Frame in protobuf-JSON: " + std::string(st.message());
      } else {
        // The browser has no CLOCK_MONOTONIC of this machine: its requests are stamped on
        // arrival (the jog's sample stamp for latency figures, as sai-host sees it).
        if (f.header().stamp_ns() == 0) {
          f.mutable_header()->set_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
        }
        r.payload = f.SerializeAsString();
      }
    }
    im.n_requests.fetch_add(1, std::memory_order_relaxed);
    std::lock_guard lk(im.mu);
    if (im.requests.size() >= im.options.request_capacity) {
      im.dropped_ingest.fetch_add(1, std::memory_order_relaxed);
      net::post(im.io, [self = shared_from_this(), id = r.id] {
        self->reply_error(id, v1::Error::RATE_LIMITED,
                          "sai-host's web request queue is full; slow down");
      });
      return;
    }
    im.requests.push_back(std::move(r));
  }
  // Replies and the session message are always queued (one per request, bounded by the rate
  // limits); telemetry is dropped (counted) while a slow browser still has kTelemetryBacklog
  // telemetry messages unsent, so it sees recent states rather than a growing backlog.
  static constexpr std::size_t kTelemetryBacklog = 6;
  void send(std::string msg, bool telemetry = false) {
    if (closed) return;
    if (telemetry &&
        (telemetry_queued >= kTelemetryBacklog || out.size() >= im.options.client_queue)) {
      im.dropped_client.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (telemetry) ++telemetry_queued;
    out.emplace_back(telemetry, std::move(msg));
    if (!writing) write_next();
  }
  void write_next() {
    writing = true;
    ws.text(true);
    auto self = shared_from_this();
    ws.async_write(net::buffer(out.front().second), [self](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close();
        return;
      }
      if (self->out.front().first) --self->telemetry_queued;
      self->out.pop_front();
      if (self->out.empty())
        self->writing = false;
      else
        self->write_next();
    });
  }
};

// One HTTP connection: static files, or the upgrade to a WsSession at /ws.
struct HttpSession : std::enable_shared_from_this<HttpSession> {
  WebServer::Impl& im;
  beast::tcp_stream stream;
  beast::flat_buffer buf;
  http::request<http::string_body> req;

  HttpSession(WebServer::Impl& i, tcp::socket s) : im(i), stream(std::move(s)) {}

  void read() {
    req = {};
    stream.expires_after(std::chrono::seconds(30));
    auto self = shared_from_this();
    http::async_read(stream, buf, req, [self](beast::error_code ec, std::size_t) {
      if (ec) {
        beast::error_code ignored;
        self->stream.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->on_request();
    });
  }
  template <class Body>
  void write(http::response<Body>&& res) {
    auto sp = std::make_shared<http::response<Body>>(std::move(res));
    auto self = shared_from_this();
    http::async_write(stream, *sp, [self, sp](beast::error_code ec, std::size_t) {
      if (ec || sp->need_eof()) {
        beast::error_code ignored;
        self->stream.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->read();
    });
  }
  void text(http::status st, const std::string& body) {
    http::response<http::string_body> res{st, req.version()};
    res.set(http::field::server, "sai-host");
    res.set(http::field::content_type, "text/plain; charset=utf-8");
    res.keep_alive(req.keep_alive());
    res.body() = body + "\n";
    res.prepare_payload();
    write(std::move(res));
  }
  void on_request() {
    im.http_requests.fetch_add(1, std::memory_order_relaxed);
    const std::string_view target(req.target());
    const auto path = target.substr(0, target.find('?'));
    if (path == "/ws") {
      if (!websocket::is_upgrade(req)) {
        text(http::status::bad_request, "/ws is the console's WebSocket endpoint");
        return;
      }
      // Same origin only: another web site open in the operator's browser must not reach the
      // robot (or its telemetry) through this loopback port.
      const std::string origin(req[http::field::origin]);
      const std::string host(req[http::field::host]);
      if (!origin.empty() && origin != "http://" + host) {
        text(http::status::forbidden, "WebSocket from origin " + origin +
                                          " refused: only pages served by this sai-host (http://" +
                                          host + ") may connect");
        return;
      }
      stream.expires_never();
      std::make_shared<WsSession>(im, stream.release_socket())->start(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      text(http::status::method_not_allowed, "only GET and HEAD");
      return;
    }
    const auto file = resolve(im.root, target);
    if (!file) {
      text(http::status::not_found, "not found: " + std::string(path.substr(0, 200)));
      return;
    }
    http::file_body::value_type body;
    beast::error_code ec;
    body.open(file->c_str(), beast::file_mode::scan, ec);
    if (ec) {
      text(http::status::not_found, "cannot open " + std::string(path.substr(0, 200)));
      return;
    }
    const auto size = body.size();
    if (req.method() == http::verb::head) {
      http::response<http::empty_body> res{http::status::ok, req.version()};
      res.set(http::field::content_type, content_type(*file));
      res.content_length(size);
      res.keep_alive(req.keep_alive());
      write(std::move(res));
      return;
    }
    http::response<http::file_body> res{std::piecewise_construct, std::make_tuple(std::move(body)),
                                        std::make_tuple(http::status::ok, req.version())};
    res.set(http::field::server, "sai-host");
    res.set(http::field::content_type, content_type(*file));
    res.set(http::field::cache_control, "no-cache");
    res.set("X-Content-Type-Options", "nosniff");
    res.content_length(size);
    res.keep_alive(req.keep_alive());
    write(std::move(res));
  }
};

}  // namespace

json WebServer::Impl::session_info() const {
  json arms = json::array();
  for (const auto& a : model.arms) {
    json vmax = json::array();
    for (const auto& l : a.limits) vmax.push_back(l.vel_max);
    arms.push_back({{"name", a.name}, {"dof", a.chain.dof()}, {"vel_max", vmax}});
  }
  json s{{"robot", model.name},
         {"arms", arms},
         {"protocol_version", proto::kProtocolVersion},
         {"state_rate_hz", options.state_rate_hz}};
  if (model.workspace) {
    const auto& w = *model.workspace;
    s["workspace"] = {{"min", {w.min.x(), w.min.y(), w.min.z()}},
                      {"max", {w.max.x(), w.max.y(), w.max.z()}}};
  }
  return s;
}

void WebServer::Impl::broadcast(const std::string& msg) {
  std::vector<std::shared_ptr<WsSession>> all;
  for (const auto& [id, s] : sessions) all.push_back(s);
  for (const auto& s : all) s->send(msg, true);
}

void WebServer::Impl::tick() {
  std::deque<v1::Frame> batch;
  {
    std::lock_guard lk(mu);
    batch.swap(queue);
  }
  for (auto& f : batch) {
    if (f.has_obstacles()) {
      scene->set_obstacles(f.obstacles());
      last_state_ns = 0;  // show it with the next state
      continue;
    }
    if (f.has_robot_state()) {
      latest_state = std::move(f);  // latest wins; sent below at state_rate_hz
      continue;
    }
    if (!sessions.empty()) broadcast(R"({"type":"telemetry","frame":)" + to_json(f) + "}");
  }
  const auto now = realtime::monotonic_ns();
  const auto period = static_cast<std::int64_t>(1e9 / std::max(0.5, options.state_rate_hz));
  if (latest_state && now - last_state_ns >= period) {
    last_state_ns = now;
    if (!sessions.empty()) {
      broadcast(R"({"type":"telemetry","frame":)" + to_json(*latest_state) + "}");
      ::foxglove::FrameTransforms tf;
      ::foxglove::SceneUpdate su;
      if (scene->build(latest_state->robot_state(), now, tf, su)) {
        broadcast(R"({"type":"scene","scene":)" + to_json(su) + R"(,"tf":)" + to_json(tf) + "}");
      }
    }
    latest_state.reset();
  }
  timer.expires_after(std::chrono::milliseconds(5));
  timer.async_wait([this](beast::error_code ec) {
    if (!ec) tick();
  });
}

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

bool WebServer::is_web_client(const std::string& client_id) {
  return client_id.compare(0, kClientPrefix.size(), kClientPrefix) == 0;
}

Result<std::unique_ptr<WebServer>> WebServer::start(const WebOptions& options,
                                                    const robot::RobotModel& model) {
  auto im = std::make_unique<Impl>();
  im->options = options;
  im->model = model;
  im->scene = std::make_unique<foxglove::SceneBuilder>(model);
  std::error_code fec;
  im->root = std::filesystem::canonical(options.root, fec);
  if (fec || !std::filesystem::is_regular_file(im->root / "index.html", fec)) {
    return make_error(ErrorCode::kNotFound,
                      "--web-root " + options.root.string() +
                          ": no index.html there; give the console's folder (web/ of the "
                          "source tree, or <prefix>/share/sai/web)");
  }
  if (!std::filesystem::is_regular_file(
          im->root / "node_modules" / "three" / "build" / "three.module.js", fec)) {
    return make_error(ErrorCode::kNotFound,
                      "--web-root " + im->root.string() +
                          ": node_modules/three is missing; run `npm ci --omit=dev` in " +
                          im->root.string() + " (versions pinned in its package-lock.json)");
  }
  if (auto listening = im->server.listen(options.address, options.port, "web console", "--web");
      !listening) {
    return std::unexpected(listening.error());
  }
  auto* p = im.get();
  p->server.accept([p](tcp::socket s) { std::make_shared<HttpSession>(*p, std::move(s))->read(); });
  p->tick();
  p->server.start("sai-web");
  return std::unique_ptr<WebServer>(new WebServer(std::move(im)));
}

WebServer::~WebServer() {
  auto* p = impl_.get();
  p->server.stop([p] {
    p->timer.cancel();
    std::vector<std::shared_ptr<WsSession>> all;
    for (const auto& [id, s] : p->sessions) all.push_back(s);
    for (const auto& s : all) s->close();
  });
}

std::uint16_t WebServer::port() const { return impl_->server.port(); }

void WebServer::publish(const v1::Frame& f) {
  auto& im = *impl_;
  std::lock_guard lk(im.mu);
  if (im.queue.size() >= im.options.queue_capacity) {
    im.dropped_ingest.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  im.queue.push_back(f);
}

void WebServer::drain_requests(std::vector<WebRequest>& out) {
  auto& im = *impl_;
  std::lock_guard lk(im.mu);
  for (auto& r : im.requests) out.push_back(std::move(r));
  im.requests.clear();
}

void WebServer::reply(const std::string& client, std::uint64_t id, const v1::Frame& f) {
  auto* p = impl_.get();
  std::string msg =
      R"({"type":"reply","id":)" + std::to_string(id) + R"(,"frame":)" + to_json(f) + "}";
  net::post(p->io, [p, client, m = std::move(msg)]() mutable {
    const auto it = p->sessions.find(client);
    if (it != p->sessions.end()) it->second->send(std::move(m));
  });
}

WebStats WebServer::stats() const {
  const auto& im = *impl_;
  return {im.clients.load(),       im.operators.load(),      im.n_requests.load(),
          im.token_refused.load(), im.dropped_ingest.load(), im.dropped_client.load(),
          im.http_requests.load()};
}

}  // namespace sai::host::web
