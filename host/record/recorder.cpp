#include "host/record/recorder.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include "shared/realtime/clock.hpp"

namespace sai::host::record {

namespace {

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string utc_stamp(std::int64_t ns, const char* fmt) {
  const std::time_t t = static_cast<std::time_t>(ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, fmt, &tm);
  return buf;
}

std::string hex(const std::string& s) {
  static const char* d = "0123456789abcdef";
  std::string out;
  for (unsigned char c : s) {
    out.push_back(d[c >> 4]);
    out.push_back(d[c & 15]);
  }
  return out;
}

void add_file(const google::protobuf::FileDescriptor* f, std::set<std::string>& seen,
              google::protobuf::FileDescriptorSet& set) {
  if (!seen.insert(f->name()).second) return;
  for (int i = 0; i < f->dependency_count(); ++i) add_file(f->dependency(i), seen, set);
  f->CopyTo(set.add_file());
}

}  // namespace

std::string sai_descriptor_set() {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  add_file(v1::Frame::descriptor()->file(), seen, set);
  return set.SerializeAsString();
}

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {
  if (options_.queue_capacity == 0) options_.queue_capacity = 1;
  descriptor_set_ = sai_descriptor_set();
}

Recorder::~Recorder() { (void)stop(); }

Result<void> Recorder::start(const std::filesystem::path& file) { return begin(file, {}); }

Result<void> Recorder::start_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    return make_error(ErrorCode::kIo, "--record " + dir.string() + ": cannot create the folder (" +
                                          ec.message() + ")");
  }
  return begin({}, dir);
}

Result<void> Recorder::begin(const std::filesystem::path& file, const std::filesystem::path& dir) {
  if (active_.load()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "already recording to " + status().path() + "; stop it first");
  }
  if (thread_.joinable()) thread_.join();  // a recording that ended on a write error
  {
    std::lock_guard lk(queue_mu_);
    queue_.clear();  // offers that raced the end of the last recording
  }
  dir_ = dir;
  files_ = 0;
  dropped_.store(0);
  status_dropped_ = 0;
  {
    std::lock_guard lk(status_mu_);
    status_.Clear();
  }
  if (auto r = open_file(dir.empty() ? file : std::filesystem::path{}); !r) return r;
  stop_.store(false);
  active_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  return {};
}

Result<void> Recorder::open_file(const std::filesystem::path& file_in) {
  std::filesystem::path file = file_in;
  const std::int64_t now_rt = realtime_ns();
  if (!dir_.empty()) {
    file = dir_ / ("sai-" + utc_stamp(now_rt, "%Y%m%dT%H%M%SZ") + "-" + std::to_string(files_ + 1) +
                   ".mcap");
  }
  if (file.extension() != ".mcap") {
    return make_error(ErrorCode::kInvalidArgument,
                      "recording file '" + file.string() + "' must end in .mcap");
  }
  auto sink = mcap::file_sink(file);
  if (!sink) return std::unexpected(sink.error());
  mcap::WriterOptions wo;
  wo.compression = options_.compression;
  wo.chunk_size = options_.chunk_size;
  wo.library = "sai-host";
  auto w = mcap::Writer::open(std::move(*sink), wo);
  if (!w) return std::unexpected(w.error());
  writer_ = std::move(*w);
  channel_by_field_.clear();
  requests_channel_ = status_channel_ = tf_channel_ = scene_channel_ = 0;
  last_scene_ns_ = 0;
  if (options_.model && !scene_) scene_ = std::make_unique<foxglove::SceneBuilder>(*options_.model);
  sequence_ = 0;
  std::string arms;
  for (const auto& a : options_.arms) arms += (arms.empty() ? "" : ",") + a;
  if (auto r = writer_->add_metadata(
          "sai", {{"robot", options_.robot_name},
                  {"arms", arms},
                  {"started_utc", utc_stamp(now_rt, "%Y-%m-%dT%H:%M:%SZ")},
                  {"log_time", "CLOCK_REALTIME ns at sai-host"},
                  {"publish_time", "Header.stamp_ns of the frame (sender's CLOCK_MONOTONIC)"}});
      !r) {
    return r;
  }
  if (!options_.robot_file.empty()) {
    std::ifstream in(options_.robot_file, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (!in) {
      return make_error(ErrorCode::kIo, "recording: cannot read the robot model " +
                                            options_.robot_file.string() + " to attach it");
    }
    if (auto r = writer_->add_attachment("robot.yaml", "application/yaml",
                                         static_cast<std::uint64_t>(now_rt),
                                         static_cast<std::uint64_t>(now_rt), ss.str());
        !r) {
      return r;
    }
  }
  ++files_;
  file_opened_ns_ = realtime::monotonic_ns();
  last_flush_ns_ = file_opened_ns_;
  std::lock_guard lk(status_mu_);
  status_.set_recording(true);
  status_.set_path(file.string());
  status_.set_files(files_);
  status_.set_messages(0);
  status_.set_bytes(writer_->stats().bytes);
  status_.set_chunks(0);
  return {};
}

bool Recorder::push(Item&& it) {
  {
    std::lock_guard lk(queue_mu_);
    if (queue_.size() >= options_.queue_capacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    queue_.push_back(std::move(it));
  }
  return true;
}

bool Recorder::offer_frame(const v1::Frame& f, std::int64_t log_time_ns) {
  if (!recording() || f.body_case() == v1::Frame::BODY_NOT_SET) return false;
  const auto* field = v1::Frame::descriptor()->FindFieldByNumber(static_cast<int>(f.body_case()));
  if (field == nullptr || field->message_type() == nullptr) return false;
  Item it;
  it.body_field = field->number();
  f.GetReflection()->GetMessage(f, field).SerializeToString(&it.data);
  it.log_ns = static_cast<std::uint64_t>(log_time_ns);
  it.publish_ns = f.header().stamp_ns();
  return push(std::move(it));
}

bool Recorder::offer_request(const std::string& client_id, const std::string& client_name,
                             const void* request, std::size_t request_size, const v1::Frame& reply,
                             std::int64_t log_time_ns) {
  if (!recording()) return false;
  Item it;
  it.data.assign(static_cast<const char*>(request), request_size);
  reply.SerializeToString(&it.reply);
  it.client_id = client_id;
  it.client_name = client_name;
  it.log_ns = static_cast<std::uint64_t>(log_time_ns);
  it.publish_ns = static_cast<std::uint64_t>(realtime::monotonic_ns());
  return push(std::move(it));
}

Result<void> Recorder::write_item(const Item& it) {
  const auto* fd = v1::Frame::descriptor();
  std::uint16_t ch = 0;
  std::string bytes;
  if (it.body_field == 0) {
    if (requests_channel_ == 0) {
      auto s = writer_->add_schema(v1::RequestRecord::descriptor()->full_name(), "protobuf",
                                   descriptor_set_);
      if (!s) return std::unexpected(s.error());
      auto c = writer_->add_channel(*s, "/sai/requests", "protobuf", {{"sai.kind", "requests"}});
      if (!c) return std::unexpected(c.error());
      requests_channel_ = static_cast<std::uint16_t>(*c + 1);
    }
    ch = static_cast<std::uint16_t>(requests_channel_ - 1);
    v1::RequestRecord rr;
    rr.set_client_id(hex(it.client_id));
    rr.set_client_name(it.client_name);
    rr.set_request_bytes(static_cast<std::uint32_t>(it.data.size()));
    if (!rr.mutable_request()->ParseFromString(it.data)) rr.clear_request();
    (void)rr.mutable_reply()->ParseFromString(it.reply);
    rr.set_accepted(!rr.reply().has_error());
    if (rr.reply().has_error()) {
      rr.set_refusal(v1::Error::Code_Name(rr.reply().error().code()) + ": " +
                     rr.reply().error().message());
    }
    rr.SerializeToString(&bytes);
  } else {
    auto found = channel_by_field_.find(it.body_field);
    if (found == channel_by_field_.end()) {
      const auto* field = fd->FindFieldByNumber(it.body_field);
      auto s = writer_->add_schema(field->message_type()->full_name(), "protobuf", descriptor_set_);
      if (!s) return std::unexpected(s.error());
      // Obstacle sets are operator commands sai-host accepted, not telemetry (never replayed).
      const bool command = it.body_field == v1::Frame::kObstacles;
      auto c = writer_->add_channel(
          *s, "/sai/" + field->name(), "protobuf",
          {{"sai.kind", command ? "command" : "telemetry"}, {"sai.frame_field", field->name()}});
      if (!c) return std::unexpected(c.error());
      found = channel_by_field_.emplace(it.body_field, *c).first;
    }
    ch = found->second;
  }
  if (auto w = writer_->write_message(
          ch, ++sequence_, it.log_ns, it.publish_ns,
          it.body_field == 0 ? std::string_view(bytes) : std::string_view(it.data));
      !w) {
    return w;
  }
  return write_scene(it);
}

Result<void> Recorder::write_scene(const Item& it) {
  if (!scene_) return {};
  if (it.body_field == v1::Frame::kObstacles) {
    v1::ObstacleSet os;
    if (os.ParseFromString(it.data)) scene_->set_obstacles(os);
    last_scene_ns_ = 0;
    return {};
  }
  const auto period = static_cast<std::int64_t>(1e9 / std::max(0.1, options_.scene_rate_hz));
  const auto log = static_cast<std::int64_t>(it.log_ns);
  if (it.body_field == v1::Frame::kPlanHorizon) {
    v1::PlanHorizon h;
    if (h.ParseFromString(it.data)) scene_->set_horizon(h, log);
    return {};
  }
  if (it.body_field != v1::Frame::kRobotState ||
      (last_scene_ns_ != 0 && log - last_scene_ns_ < period)) {
    return {};
  }
  v1::RobotState rs;
  ::foxglove::FrameTransforms tf;
  ::foxglove::SceneUpdate su;
  if (!rs.ParseFromString(it.data) || !scene_->build(rs, log, tf, su)) return {};
  last_scene_ns_ = log;
  for (auto [chan, topic, d] :
       {std::tuple{&tf_channel_, "/tf", ::foxglove::FrameTransforms::descriptor()},
        std::tuple{&scene_channel_, "/sai/scene", ::foxglove::SceneUpdate::descriptor()}}) {
    if (*chan != 0) continue;
    auto s = writer_->add_schema(d->full_name(), "protobuf", foxglove::descriptor_set(d));
    if (!s) return std::unexpected(s.error());
    auto c = writer_->add_channel(*s, topic, "protobuf", {{"sai.kind", "scene"}});
    if (!c) return std::unexpected(c.error());
    *chan = static_cast<std::uint16_t>(*c + 1);
  }
  if (auto w = writer_->write_message(static_cast<std::uint16_t>(tf_channel_ - 1), ++sequence_,
                                      it.log_ns, it.publish_ns, tf.SerializeAsString());
      !w) {
    return w;
  }
  return writer_->write_message(static_cast<std::uint16_t>(scene_channel_ - 1), ++sequence_,
                                it.log_ns, it.publish_ns, su.SerializeAsString());
}

Result<void> Recorder::write_status() {
  if (status_channel_ == 0) {
    auto s = writer_->add_schema(v1::RecordStatus::descriptor()->full_name(), "protobuf",
                                 descriptor_set_);
    if (!s) return std::unexpected(s.error());
    auto c = writer_->add_channel(*s, "/sai/record_status", "protobuf", {{"sai.kind", "recorder"}});
    if (!c) return std::unexpected(c.error());
    status_channel_ = static_cast<std::uint16_t>(*c + 1);
  }
  v1::RecordStatus st = status();
  st.set_dropped(dropped_.load());
  status_dropped_ = st.dropped();
  const auto now = static_cast<std::uint64_t>(realtime_ns());
  return writer_->write_message(static_cast<std::uint16_t>(status_channel_ - 1), ++sequence_, now,
                                static_cast<std::uint64_t>(realtime::monotonic_ns()),
                                st.SerializeAsString());
}

Result<void> Recorder::close_file() {
  if (!writer_) return {};
  auto r = write_status();
  if (r) r = writer_->close();
  {
    std::lock_guard lk(status_mu_);
    status_.set_messages(writer_->stats().messages);
    status_.set_bytes(writer_->stats().bytes);
    status_.set_chunks(writer_->stats().chunks);
  }
  writer_.reset();
  return r;
}

void Recorder::run() {
  pthread_setname_np(pthread_self(), "sai-record");
  std::deque<Item> batch;
  std::string error;
  while (true) {
    {
      std::unique_lock lk(queue_mu_);
      queue_cv_.wait_for(lk, std::chrono::milliseconds(20),
                         [this] { return stop_.load() || !queue_.empty(); });
      batch.swap(queue_);
    }
    const bool stopping = stop_.load();
    Result<void> r;
    for (const auto& it : batch) {
      // Directory mode: a new file once this one is big (written + open chunk) or old enough.
      if (!dir_.empty() &&
          ((options_.rotate_bytes > 0 &&
            writer_->stats().bytes + writer_->pending_chunk_bytes() >= options_.rotate_bytes) ||
           (options_.rotate_ns > 0 &&
            realtime::monotonic_ns() - file_opened_ns_ >= options_.rotate_ns))) {
        r = close_file();
        if (r) r = open_file({});
        if (!r) break;
      }
      r = write_item(it);
      if (!r) break;
    }
    batch.clear();
    const std::int64_t now = realtime::monotonic_ns();
    if (r && dropped_.load() != status_dropped_) r = write_status();
    if (r && now - last_flush_ns_ >= options_.flush_interval_ns) {
      r = writer_->flush_chunk();
      last_flush_ns_ = now;
    }
    if (r && writer_) {
      std::lock_guard lk(status_mu_);
      status_.set_messages(writer_->stats().messages);
      status_.set_bytes(writer_->stats().bytes);
      status_.set_chunks(writer_->stats().chunks);
      status_.set_dropped(dropped_.load());
    }
    if (!r) {
      error = r.error().message;
      break;
    }
    if (stopping) {
      std::lock_guard lk(queue_mu_);
      if (queue_.empty()) break;
    }
  }
  Result<void> closed;
  if (error.empty()) {
    closed = close_file();
    if (!closed) error = closed.error().message;
  } else {
    writer_.reset();  // the sink failed: leave what was written (readable up to its last chunk)
  }
  active_.store(false, std::memory_order_release);
  {
    std::lock_guard lk(queue_mu_);
    queue_.clear();
  }
  std::lock_guard lk(status_mu_);
  status_.set_recording(false);
  status_.set_dropped(dropped_.load());
  if (!error.empty()) status_.set_last_error(error);
}

v1::RecordStatus Recorder::stop() {
  if (thread_.joinable()) {
    active_.store(false, std::memory_order_release);  // no more offers; the queue is drained
    stop_.store(true);
    queue_cv_.notify_all();
    thread_.join();
  }
  return status();
}

v1::RecordStatus Recorder::status() const {
  std::lock_guard lk(status_mu_);
  return status_;
}

}  // namespace sai::host::record
