// libsai_client: the C++ operator client (issue 4 §4), the reference for GUI writers.
// A Client is one session: a DEALER to sai-host's ROUTER (requests; exactly one reply each, in
// order) and a SUB to its telemetry PUB, both CURVE clients unless `insecure`. Streams (teleop,
// jog) are sent without waiting (send_async) and their replies collected later (poll_replies).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "proto/codec.hpp"
#include "shared/error.hpp"

namespace sai::client {

struct ClientOptions {
  std::string endpoint = "tcp://127.0.0.1:7500";  // requests; telemetry on port + 1
  bool insecure = false;
  std::string server_key_file;  // server's public key (Z85)
  std::string key_file;         // this client's secret key (Z85); public derived from it
  std::string name = "saictl";
  v1::Role role = v1::ROLE_OPERATOR;
  int timeout_ms = 2000;
  bool telemetry = true;  // also subscribe to telemetry
};

class Client {
 public:
  // Connects and says hello; the Welcome is kept (robot, arms).
  static Result<std::unique_ptr<Client>> connect(const ClientOptions& options);
  ~Client();

  const v1::Welcome& welcome() const { return welcome_; }
  // Sends one request and waits for its reply (earlier async replies are collected first).
  // An Error reply is returned as a frame (has_error()); transport failure / timeout as Error.
  Result<v1::Frame> request(v1::Frame f);
  // The same with its own reply timeout (e.g. the e-stop acknowledgement).
  Result<v1::Frame> request(v1::Frame f, int timeout_ms);
  // Sends without waiting; the reply is counted by poll_replies.
  Result<void> send_async(v1::Frame f);
  // Collects replies of async requests for up to timeout_ms; returns how many arrived.
  int poll_replies(int timeout_ms);
  std::uint64_t outstanding() const { return outstanding_; }
  std::uint64_t async_errors() const { return async_errors_; }
  const std::optional<v1::Error>& last_async_error() const { return last_async_error_; }

  // Sends raw bytes as one request (for tests of malformed input) and waits for the reply.
  Result<v1::Frame> request_raw(const std::string& bytes);

  // Convenience requests: Error replies become sai::Error with the server's message.
  Result<void> acquire_lease();
  Result<void> release_lease();
  Result<v1::Status> status();
  Result<void> simple(v1::Frame f);  // expects Ok

  // Next telemetry frame (robot_state or timing), or nullopt after timeout_ms.
  std::optional<v1::Frame> next_telemetry(int timeout_ms);
  // Latest robot state seen within timeout_ms (drains the queue).
  std::optional<v1::RobotState> latest_state(int timeout_ms);

  std::uint64_t next_seq() { return ++seq_; }
  const std::string& name() const { return options_.name; }

 private:
  struct Impl;
  Client(std::unique_ptr<Impl> impl, ClientOptions options);
  Result<v1::Frame> wait_reply(int timeout_ms);
  std::unique_ptr<Impl> impl_;
  ClientOptions options_;
  v1::Welcome welcome_;
  std::uint64_t seq_ = 0;
  std::uint64_t outstanding_ = 0;
  std::uint64_t async_errors_ = 0;
  std::optional<v1::Error> last_async_error_;
};

// Error reply -> sai::Error text ("LEASE_HELD: ...").
std::string describe(const v1::Error& e);

v1::Pose make_pose(double x, double y, double z, double qw = 1, double qx = 0, double qy = 0,
                   double qz = 0);

}  // namespace sai::client
