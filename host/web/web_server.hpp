// WebServer: the browser operator console (issue 19 §3, docs/web.md). One Boost.Beast thread
// (the library the Foxglove server uses) serves, on a loopback port by default,
//   GET /...   the static files of the console folder (web/: index.html, its modules and the npm
//              packages in web/node_modules after `npm ci`); nothing outside that folder
//   GET /ws    a WebSocket carrying the protocol as protobuf-JSON (proto3 JSON mapping, field
//              names as in proto/sai/v1/sai.proto) of sai.v1.Frame:
//     browser -> host  {"id": N, "frame": {...Frame...}}         a request
//     host -> browser  {"type": "session", ...}                  once: role, robot, arms
//                      {"type": "reply", "id": N, "frame": {...}} exactly one per request
//                      {"type": "telemetry", "frame": {...}}      RobotState (at most
//                                                                  state_rate_hz), SkillStatus,
//                                                                  PourStatus, ... as relayed
//                      {"type": "scene", "scene": {...}, "tf": {...}}  foxglove.SceneUpdate
//                                           (the arms' capsules, obstacles) and FrameTransforms
//                                           (world -> link0 -> ... -> ee) as JSON
// Requests are not handled here: the gateway thread takes them (drain_requests) into the same
// GatewayCore as ZMQ clients, with the transport's credentials, and answers through reply(). A
// session is an operator when its WebSocket URL carries a valid operator token (/ws?token=T,
// proto/web_token.hpp, `saictl web-token`) until the token expires; otherwise an observer (its
// hello may not claim the operator role: NOT_PERMITTED, as for an observer key over ZMQ).
// Like the Foxglove server, nothing here blocks the gateway thread: bounded queues both ways,
// full queues drop telemetry (counted; a slow browser gets recent states, not a backlog), never
// a reply, and a request that finds the inbound queue full is answered RATE_LIMITED by this
// thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "proto/codec.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host::web {

struct WebOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 8080;   // 0: an ephemeral port (port() tells which)
  std::filesystem::path root;  // the console's folder (index.html)
  // proto::web_token_secret of server.key; empty: no operator tokens (every session observes).
  std::string token_secret;
  std::size_t queue_capacity = 4096;  // telemetry frames waiting for the server thread
  std::size_t request_capacity = 1024;
  std::size_t client_queue = 256;  // messages waiting per browser (replies are never dropped)
  std::size_t max_message = 64 * 1024;
  double state_rate_hz = 20.0;  // RobotState and scene to browsers, at most this often
};

// One browser request for GatewayCore.
struct WebRequest {
  std::string client;   // routing id for GatewayCore ("\0web#N": never a ZMQ routing id)
  std::string user_id;  // "web:<token nonce>" (operator token) or "web-observer#N"
  bool may_operate = false;
  std::uint64_t id = 0;  // the browser's request id, echoed in the reply
  std::string payload;   // binary protobuf Frame; empty when the JSON did not convert
  std::string error;     // why it did not convert (the MALFORMED reply's detail)
};

struct WebStats {
  std::uint64_t clients = 0;
  std::uint64_t operators = 0;  // connected with a valid token
  std::uint64_t requests = 0;
  std::uint64_t token_refused = 0;
  std::uint64_t dropped_ingest = 0;
  std::uint64_t dropped_client = 0;
  std::uint64_t http_requests = 0;
};

class WebServer {
 public:
  static Result<std::unique_ptr<WebServer>> start(const WebOptions& options,
                                                  const robot::RobotModel& model);
  ~WebServer();
  std::uint16_t port() const;
  // Gateway thread: telemetry and accepted ObstacleSets. Never blocks on the network.
  void publish(const v1::Frame& f);
  // Gateway thread: the requests received since the last call.
  void drain_requests(std::vector<WebRequest>& out);
  // Gateway thread: the reply to request `id` of `client` (dropped if it has gone).
  void reply(const std::string& client, std::uint64_t id, const v1::Frame& f);
  static bool is_web_client(const std::string& client_id);
  WebStats stats() const;

  struct Impl;

 private:
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sai::host::web
