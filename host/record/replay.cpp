#include "host/record/replay.hpp"

#include <cmath>

#include "shared/mcap/mcap_reader.hpp"

namespace sai::host::record {

Result<std::vector<ReplayFrame>> load_telemetry(const std::filesystem::path& path) {
  std::vector<ReplayFrame> out;
  std::string bad;
  const auto* fd = v1::Frame::descriptor();
  auto scanned = mcap::scan(path, [&](const mcap::MessageView& m) {
    if (!bad.empty() || m.channel->message_encoding != "protobuf") return;
    const auto kind = m.channel->metadata.find("sai.kind");
    const auto field = m.channel->metadata.find("sai.frame_field");
    if (kind == m.channel->metadata.end() || kind->second != "telemetry" ||
        field == m.channel->metadata.end()) {
      return;
    }
    const auto* f = fd->FindFieldByName(field->second);
    if (f == nullptr || f->message_type() == nullptr || f->containing_oneof() == nullptr) {
      bad = "channel " + m.channel->topic + ": sai.frame_field '" + field->second +
            "' is not a Frame body of this protocol version";
      return;
    }
    ReplayFrame rf;
    rf.log_ns = m.log_time_ns;
    auto* body = rf.frame.GetReflection()->MutableMessage(&rf.frame, f);
    if (!body->ParseFromArray(m.data.data(), static_cast<int>(m.data.size()))) {
      bad = "channel " + m.channel->topic + ": message " + std::to_string(m.sequence) +
            " does not parse as " + f->message_type()->full_name();
      return;
    }
    out.push_back(std::move(rf));
  });
  if (!scanned) return std::unexpected(scanned.error());
  if (!bad.empty()) return make_error(ErrorCode::kParse, path.string() + ": " + bad);
  if (out.empty()) {
    return make_error(ErrorCode::kNotFound,
                      path.string() + ": no telemetry channels (sai.kind = telemetry) to replay");
  }
  return out;
}

Replayer::~Replayer() { stop(); }

void Replayer::join() {
  cancel_.store(true);
  if (loader_.joinable()) loader_.join();
  cancel_.store(false);
}

Result<void> Replayer::start(const std::filesystem::path& path, double speed) {
  if (!(speed > 0.0 && speed <= 100.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "replay speed " + std::to_string(speed) + " is outside (0, 100]");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return make_error(ErrorCode::kNotFound,
                      path.string() + ": no such recording on sai-host's machine");
  }
  stop();
  {
    std::lock_guard lk(mu_);
    frames_.clear();
    error_.clear();
    next_ = 0;
    t0_ = 0;
    sent_ = 0;
    speed_ = speed;
  }
  loaded_.store(false);
  active_.store(true, std::memory_order_release);
  loader_ = std::thread([this, path] {
    auto frames = load_telemetry(path);
    std::lock_guard lk(mu_);
    if (!frames) {
      error_ = frames.error().message;
      active_.store(false, std::memory_order_release);
      return;
    }
    frames_ = std::move(*frames);
    loaded_.store(true, std::memory_order_release);
  });
  return {};
}

void Replayer::stop() {
  join();
  active_.store(false, std::memory_order_release);
  loaded_.store(false);
}

std::string Replayer::last_error() const {
  std::lock_guard lk(mu_);
  return error_;
}

void Replayer::due(std::int64_t now_ns, std::vector<v1::Frame>& out) {
  if (!active() || !loaded_.load(std::memory_order_acquire)) return;
  std::unique_lock lk(mu_, std::try_to_lock);
  if (!lk.owns_lock()) return;
  if (t0_ == 0) t0_ = now_ns;
  const std::uint64_t base = frames_.front().log_ns;
  while (next_ < frames_.size()) {
    const auto& f = frames_[next_];
    const double offset = static_cast<double>(f.log_ns - std::min(f.log_ns, base)) / speed_;
    if (static_cast<double>(now_ns - t0_) < offset) break;
    out.push_back(f.frame);
    ++next_;
    ++sent_;
  }
  if (next_ >= frames_.size()) active_.store(false, std::memory_order_release);
}

}  // namespace sai::host::record
