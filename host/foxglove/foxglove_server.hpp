// FoxgloveServer: sai-host's live 3-D view for Foxglove Studio (issue 19 §2), the Foxglove
// WebSocket protocol (subprotocol foxglove.websocket.v1) on Boost.Beast, loopback by default.
// On connect: serverInfo, then advertise of the channels (protobuf encoding, schema = base64
// FileDescriptorSet):
//   /sai/robot_state  sai.v1.RobotState   joint states, end-effector poses, wrench, goals
//   /sai/timing       sai.v1.TimingStats
//   /sai/skill_status sai.v1.SkillStatus
//   /tf               foxglove.FrameTransforms  world -> <arm>/link0 -> ... <arm>/link<dof> ->
//   <arm>/ee /sai/scene        foxglove.SceneUpdate      the arms' collision capsules (cylinder +
//   two
//                                               spheres each) and the obstacles operators set
// Clients subscribe / unsubscribe by channel id; each message goes out as a binary frame
// (opcode 1, subscription id, log time ns, payload). The gateway thread only copies a frame into
// a bounded queue (publish(); full: dropped and counted); conversion, FK and every socket
// operation run on the server's own thread, and a client whose send queue is full loses
// messages (counted) instead of slowing anyone down.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "proto/codec.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host::foxglove {

struct FoxgloveOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 8765;          // 0: an ephemeral port (port() tells which)
  std::size_t queue_capacity = 4096;  // frames from the gateway waiting for the server thread
  std::size_t client_queue = 512;     // messages waiting per client
  double scene_rate_hz = 10.0;        // /tf and /sai/scene from robot states, at most this often
};

struct FoxgloveStats {
  std::uint64_t clients = 0;  // connected now
  std::uint64_t messages_sent = 0;
  std::uint64_t dropped_ingest = 0;  // publish() while the queue was full
  std::uint64_t dropped_client = 0;  // a client's send queue was full
};

class FoxgloveServer {
 public:
  static Result<std::unique_ptr<FoxgloveServer>> start(const FoxgloveOptions& options,
                                                       const robot::RobotModel& model);
  ~FoxgloveServer();  // closes every connection, joins the thread
  std::uint16_t port() const;
  // Gateway thread: telemetry frames and accepted ObstacleSets. Never blocks on the network.
  void publish(const v1::Frame& f, std::int64_t log_time_ns);
  FoxgloveStats stats() const;

  struct Impl;

 private:
  explicit FoxgloveServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sai::host::foxglove
