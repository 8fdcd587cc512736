// The web console's endpoint (issue 19 §3, host/web/web_server.hpp) with a real HTTP/WebSocket
// client (Boost.Beast) on loopback: static files from the console folder and nothing outside it,
// WebSockets from other origins refused, the session role from the operator token (valid:
// operator; none, forged or from another key: observer), and browser requests going through the
// same GatewayCore as ZMQ clients with the refusal codes they get (NOT_PERMITTED for an observer
// claiming the operator role, the lease or a jog; MALFORMED for bad JSON).
#include <sys/socket.h>

#include <utility>  // before Boost.Asio (its awaitable.hpp needs std::exchange)

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include <gtest/gtest.h>

#include "host/gateway/gateway_core.hpp"
#include "host/web/web_server.hpp"
#include "proto/curve_keys.hpp"
#include "proto/web_token.hpp"
#include "support/temp_dir.hpp"
#include "support/wait.hpp"

namespace {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;
using namespace sai;

void write_file(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

class WebServerTest : public test::TempDirTest {
 protected:
  WebServerTest() : TempDirTest("web") {}
  void SetUp() override {
    TempDirTest::SetUp();
    root_ = dir_ / "web";
    write_file(root_ / "index.html", "<!doctype html><title>sai</title>");
    write_file(root_ / "node_modules/three/build/three.module.js", "export const REVISION = 1;");
    write_file(dir_ / "secret.txt", "not for browsers");
    auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    ASSERT_TRUE(m.has_value()) << m.error().message;
    model_ = *m;
    auto c = host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
    ASSERT_TRUE(c.has_value()) << c.error().message;
    core_ = std::make_unique<host::GatewayCore>(*c, model_);
    auto kp = proto::generate_curve_keypair();
    ASSERT_TRUE(kp.has_value());
    secret_ = *proto::web_token_secret(kp->secret_key);
    host::web::WebOptions o;
    o.port = 0;
    o.root = root_;
    o.token_secret = secret_;
    auto s = host::web::WebServer::start(o, model_);
    ASSERT_TRUE(s.has_value()) << s.error().message;
    server_ = std::move(*s);
  }
  void TearDown() override {
    server_.reset();
    TempDirTest::TearDown();
  }

  http::response<http::string_body> get(const std::string& target) {
    tcp::socket sock(io_);
    sock.connect({net::ip::make_address("127.0.0.1"), server_->port()});
    http::request<http::string_body> req{http::verb::get, target, 11};
    req.set(http::field::host, "127.0.0.1");
    http::write(sock, req);
    beast::flat_buffer buf;
    http::response<http::string_body> res;
    http::read(sock, buf, res);
    return res;
  }

  struct Ws {
    websocket::stream<tcp::socket> ws;
    beast::flat_buffer buf;
    explicit Ws(net::io_context& io) : ws(io) {}
    json read() {
      buf.consume(buf.size());
      ws.read(buf);
      return json::parse(beast::buffers_to_string(buf.data()));
    }
    void send(const json& j) { ws.write(net::buffer(j.dump())); }
  };
  std::unique_ptr<Ws> open(const std::string& target, const std::string& origin = "") {
    auto w = std::make_unique<Ws>(io_);
    w->ws.next_layer().connect({net::ip::make_address("127.0.0.1"), server_->port()});
    timeval tv{20, 0};  // a missing message fails the test instead of hanging it
    ::setsockopt(w->ws.next_layer().native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    const std::string host = "127.0.0.1:" + std::to_string(server_->port());
    const std::string org = origin.empty() ? "http://" + host : origin;
    w->ws.set_option(websocket::stream_base::decorator(
        [org](websocket::request_type& r) { r.set(http::field::origin, org); }));
    w->ws.handshake(host, target);
    return w;
  }
  // What the gateway thread does with browser requests (Gateway::Impl::serve_web).
  void pump() {
    std::vector<host::web::WebRequest> in;
    ASSERT_TRUE(test::wait_until([&] {
      server_->drain_requests(in);
      return !in.empty();
    }));
    for (auto& r : in) {
      requests_.push_back(r);
      host::PeerCredentials peer;
      peer.user_id = r.user_id;
      peer.max_role = r.may_operate ? v1::ROLE_OPERATOR : v1::ROLE_OBSERVER;
      now_ += 1000000;
      v1::Frame reply =
          core_->on_request(r.client, peer, r.payload.data(), r.payload.size(), now_, to_rt_);
      if (reply.has_error() && !r.error.empty()) {
        reply.mutable_error()->set_message(reply.error().message() + ": " + r.error);
      }
      server_->reply(r.client, r.id, reply);
    }
  }
  // Sends one request and returns its reply's frame (telemetry in between is skipped).
  json call(Ws& w, std::uint64_t id, const json& body) {
    json frame = body;
    frame["header"] = {{"version", proto::kProtocolVersion}};
    w.send({{"id", id}, {"frame", frame}});
    pump();
    for (int i = 0; i < 100; ++i) {
      const json m = w.read();
      if (m["type"] == "reply" && m["id"] == id) return m["frame"];
    }
    ADD_FAILURE() << "no reply to request " << id;
    return json::object();
  }
  std::string token() {
    return proto::make_web_token(secret_, static_cast<std::int64_t>(std::time(nullptr)), 60.0)
        ->text;
  }

  net::io_context io_;
  fs::path root_;
  robot::RobotModel model_;
  std::unique_ptr<host::GatewayCore> core_;
  std::string secret_;
  std::unique_ptr<host::web::WebServer> server_;
  std::vector<host::web::WebRequest> requests_;
  std::vector<v1::Frame> to_rt_;
  std::int64_t now_ = 1'000'000'000;
};

TEST_F(WebServerTest, ServesTheConsoleFolderAndNothingOutsideIt) {
  auto index = get("/");
  EXPECT_EQ(index.result(), http::status::ok);
  EXPECT_NE(index.body().find("<title>sai</title>"), std::string::npos);
  EXPECT_EQ(index[http::field::content_type], "text/html; charset=utf-8");
  auto js = get("/node_modules/three/build/three.module.js?v=1");
  EXPECT_EQ(js.result(), http::status::ok);
  EXPECT_EQ(js[http::field::content_type], "text/javascript; charset=utf-8");
  for (const std::string bad :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/node_modules/../../secret.txt", "//etc/passwd",
        "/missing.js", "/node_modules"}) {
    auto r = get(bad);
    EXPECT_EQ(r.result(), http::status::not_found) << bad;
    EXPECT_EQ(r.body().find("not for browsers"), std::string::npos) << bad;
  }
}

TEST_F(WebServerTest, RefusesWebSocketsFromOtherOrigins) {
  EXPECT_THROW(open("/ws", "http://evil.example"), beast::system_error);
  EXPECT_NO_THROW(open("/ws"));
}

TEST_F(WebServerTest, StartRefusesAFolderWithoutTheConsoleOrItsPackages) {
  host::web::WebOptions o;
  o.port = 0;
  o.root = dir_ / "nothing-here";
  auto s = host::web::WebServer::start(o, model_);
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(s.error().message.find("no index.html"), std::string::npos) << s.error().message;
  fs::remove_all(root_ / "node_modules");
  o.root = root_;
  s = host::web::WebServer::start(o, model_);
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(s.error().message.find("npm ci"), std::string::npos) << s.error().message;
}

TEST_F(WebServerTest, ATokenMakesAnOperatorSessionWhoseRequestsReachTheGatewayCore) {
  auto w = open("/ws?token=" + token());
  const json s = w->read();
  EXPECT_EQ(s["type"], "session");
  EXPECT_EQ(s["role"], "operator");
  EXPECT_EQ(s["robot"], "jaco2");
  EXPECT_EQ(s["arms"][0]["name"], "arm");
  EXPECT_FALSE(s.contains("auth_error"));
  const json welcome =
      call(*w, 1, {{"hello", {{"client_name", "browser"}, {"role", "ROLE_OPERATOR"}}}});
  EXPECT_TRUE(welcome.contains("welcome")) << welcome.dump();
  ASSERT_FALSE(requests_.empty());
  EXPECT_TRUE(requests_.back().may_operate);
  EXPECT_EQ(requests_.back().user_id.rfind("web:", 0), 0u) << requests_.back().user_id;
  EXPECT_TRUE(host::web::WebServer::is_web_client(requests_.back().client));
  const json lease = call(*w, 2, {{"lease", {{"action", "ACQUIRE"}}}});
  EXPECT_TRUE(lease["lease_reply"]["held"].get<bool>()) << lease.dump();
  to_rt_.clear();
  const json jog = call(*w, 3, {{"jog", {{"arm", "arm"}, {"velocity", {0.1, 0, 0, 0, 0, 0, 0}}}}});
  EXPECT_TRUE(jog.contains("ok")) << jog.dump();
  ASSERT_EQ(to_rt_.size(), 1u);
  EXPECT_TRUE(to_rt_[0].has_jog());
  EXPECT_NE(to_rt_[0].jog().sample_stamp_ns(), 0u);  // stamped on arrival
}

TEST_F(WebServerTest, AnObserverIsRefusedOperatorActionsWithTheGatewayCodes) {
  auto w = open("/ws");
  const json s = w->read();
  EXPECT_EQ(s["role"], "observer");
  const json claim =
      call(*w, 1, {{"hello", {{"client_name", "browser"}, {"role", "ROLE_OPERATOR"}}}});
  EXPECT_EQ(claim["error"]["code"], "NOT_PERMITTED") << claim.dump();
  EXPECT_FALSE(requests_.back().may_operate);
  const json hello =
      call(*w, 2, {{"hello", {{"client_name", "browser"}, {"role", "ROLE_OBSERVER"}}}});
  EXPECT_TRUE(hello.contains("welcome")) << hello.dump();
  const json lease = call(*w, 3, {{"lease", {{"action", "ACQUIRE"}}}});
  EXPECT_EQ(lease["error"]["code"], "NOT_PERMITTED") << lease.dump();
  to_rt_.clear();
  const json jog = call(*w, 4, {{"jog", {{"arm", "arm"}, {"velocity", {0.1, 0, 0, 0, 0, 0, 0}}}}});
  EXPECT_EQ(jog["error"]["code"], "NOT_PERMITTED") << jog.dump();
  EXPECT_TRUE(to_rt_.empty());
  const json status = call(*w, 5, {{"status_request", json::object()}});
  EXPECT_TRUE(status.contains("status")) << status.dump();
}

TEST_F(WebServerTest, ForgedExpiredOrForeignTokensObserveWithTheReason) {
  auto other = proto::generate_curve_keypair();
  const auto foreign = proto::make_web_token(*proto::web_token_secret(other->secret_key),
                                             static_cast<std::int64_t>(std::time(nullptr)), 60.0);
  const auto expired = proto::make_web_token(secret_, 1000, 60.0);
  for (const std::string& t :
       {foreign->text, expired->text, std::string("v1.1.nonsense"), token() + "0"}) {
    auto w = open("/ws?token=" + t);
    const json s = w->read();
    EXPECT_EQ(s["role"], "observer") << t;
    ASSERT_TRUE(s.contains("auth_error")) << t;
    const json claim =
        call(*w, 1, {{"hello", {{"client_name", "forger"}, {"role", "ROLE_OPERATOR"}}}});
    EXPECT_EQ(claim["error"]["code"], "NOT_PERMITTED") << claim.dump();
  }
  EXPECT_EQ(server_->stats().token_refused, 4u);
}

TEST_F(WebServerTest, BadJsonIsMalformedAndTelemetryReachesBrowsers) {
  auto w = open("/ws");
  (void)w->read();
  const json bad = call(*w, 9, {{"no_such_body", 1}});
  EXPECT_EQ(bad["error"]["code"], "MALFORMED") << bad.dump();
  EXPECT_NE(bad["error"]["message"].get<std::string>().find("protobuf-JSON"), std::string::npos);
  EXPECT_EQ(core_->malformed(), 1u);
  const json nan =
      call(*w, 10, {{"jog", {{"arm", "arm"}, {"velocity", {"NaN", 0, 0, 0, 0, 0, 0}}}}});
  EXPECT_TRUE(nan.contains("error")) << nan.dump();
  v1::Frame st;
  auto* a = st.mutable_robot_state()->add_arms();
  st.mutable_robot_state()->set_robot("jaco2");
  a->set_arm("arm");
  for (int k = 0; k < 7; ++k) a->add_position(0.1 * k);
  server_->publish(st);
  bool state = false, scene = false;
  for (int i = 0; i < 50 && !(state && scene); ++i) {
    const json m = w->read();
    if (m["type"] == "telemetry" && m["frame"].contains("robot_state")) {
      state = true;
      EXPECT_DOUBLE_EQ(m["frame"]["robot_state"]["arms"][0]["position"][1].get<double>(), 0.1);
    }
    if (m["type"] == "scene") {
      scene = true;
      EXPECT_FALSE(m["scene"]["entities"].empty());
    }
  }
  EXPECT_TRUE(state);
  EXPECT_TRUE(scene);
}

}  // namespace
