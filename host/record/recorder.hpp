// Recorder: sai-host's session recordings in MCAP (issue 19 §1, docs/recording.md). The gateway
// thread offers every telemetry frame it relays or produces and every operator request with its
// reply; offers go into a bounded queue (a short mutex hold, no I/O, no waiting) and a full queue
// drops the offer and counts it. The recorder's own thread ("sai-record") serialises them into
// MCAP with protobuf encoding: one channel per Frame body ("/sai/robot_state", "/sai/timing",
// "/sai/skill_status", ...: schema = the body's message type, schema data = the
// FileDescriptorSet of proto/sai/v1), "/sai/requests" (RequestRecord: request, reply, refusal
// reason) and "/sai/record_status" (RecordStatus, written whenever drops grew and at the end, so
// drops are in the file). The robot model is attached (robot.yaml) and described in a Metadata
// record "sai". Chunks are closed by size or every flush interval, so a killed sai-host leaves a
// file readable up to its last chunk (`sai-record recover` writes the summary back).
// log_time = CLOCK_REALTIME ns when sai-host handled the frame (what Foxglove shows);
// publish_time = the frame's Header.stamp_ns (the sender's CLOCK_MONOTONIC).
// Directory mode (sai-host --record DIR) names files DIR/sai-YYYYmmddTHHMMSSZ-N.mcap and starts
// a new one when the current one exceeds rotate_bytes or rotate_ns.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "host/foxglove/scene.hpp"
#include "proto/codec.hpp"
#include "shared/error.hpp"
#include "shared/mcap/mcap_writer.hpp"

namespace sai::host::record {

struct RecorderOptions {
  mcap::Compression compression = mcap::Compression::kZstd;
  std::size_t queue_capacity = 8192;             // offers waiting for the recorder thread
  std::size_t chunk_size = 256 * 1024;           // uncompressed bytes per chunk
  std::int64_t flush_interval_ns = 500'000'000;  // a chunk is closed at least this often
  std::uint64_t rotate_bytes = 0;                // directory mode: 0 = no size limit
  std::int64_t rotate_ns = 0;                    // directory mode: 0 = no time limit
  std::filesystem::path robot_file;              // attached as robot.yaml when set
  std::string robot_name;
  std::vector<std::string> arms;
  // When set: /tf (foxglove.FrameTransforms) and /sai/scene (foxglove.SceneUpdate) are written
  // from the robot states at most scene_rate_hz, as the live Foxglove view shows them.
  std::shared_ptr<const robot::RobotModel> model;
  double scene_rate_hz = 10.0;
};

// The FileDescriptorSet (binary) of proto/sai/v1: every recording's schema data.
std::string sai_descriptor_set();

class Recorder {
 public:
  explicit Recorder(RecorderOptions options);
  ~Recorder();  // stops (and closes the file) if recording
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Creates `file` (never overwrites) and starts the thread. Fails while recording.
  Result<void> start(const std::filesystem::path& file);
  // Rotating recordings into `dir` (created if missing).
  Result<void> start_directory(const std::filesystem::path& dir);
  // Drains the queue, writes the summary, closes the file; the final status.
  v1::RecordStatus stop();
  bool recording() const { return active_.load(std::memory_order_acquire); }

  // Gateway thread. False when not recording or dropped (queue full; counted).
  bool offer_frame(const v1::Frame& f, std::int64_t log_time_ns);
  bool offer_request(const std::string& client_id, const std::string& client_name,
                     const void* request, std::size_t request_size, const v1::Frame& reply,
                     std::int64_t log_time_ns);
  v1::RecordStatus status() const;
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  struct Item {
    int body_field = 0;  // Frame body field number; 0 = a request
    std::string data;    // body bytes, or the raw request
    std::string reply;   // the reply Frame (requests)
    std::string client_id, client_name;
    std::uint64_t log_ns = 0, publish_ns = 0;
  };
  Result<void> begin(const std::filesystem::path& file, const std::filesystem::path& dir);
  Result<void> open_file(const std::filesystem::path& file);
  Result<void> write_item(const Item& it);
  Result<void> write_scene(const Item& it);
  Result<void> write_status();
  Result<void> close_file();
  bool push(Item&& it);
  void run();

  RecorderOptions options_;
  std::atomic<bool> active_{false};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> dropped_{0};
  mutable std::mutex queue_mu_;
  std::condition_variable queue_cv_;
  std::deque<Item> queue_;
  std::thread thread_;

  // Recorder thread (and start/stop while it is not running).
  std::unique_ptr<mcap::Writer> writer_;
  std::filesystem::path dir_;  // directory mode when not empty
  std::int64_t file_opened_ns_ = 0;
  std::int64_t last_flush_ns_ = 0;
  std::uint64_t status_dropped_ = 0;  // drops already written to the file
  std::uint64_t files_ = 0;
  std::map<int, std::uint16_t> channel_by_field_;  // Frame body field -> channel id
  std::uint16_t requests_channel_ = 0, status_channel_ = 0;
  std::uint32_t sequence_ = 0;
  std::string descriptor_set_;
  std::unique_ptr<foxglove::SceneBuilder> scene_;
  std::uint16_t tf_channel_ = 0, scene_channel_ = 0;  // id + 1
  std::int64_t last_scene_ns_ = 0;

  mutable std::mutex status_mu_;
  v1::RecordStatus status_;  // path, counters, last_error; refreshed by the recorder thread
};

}  // namespace sai::host::record
