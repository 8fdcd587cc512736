// The fault campaign's fixture (issue 13 §6, docs/safety.md "Fault campaign"): real sai-rt (sim
// HAL, optional --inject schedule) + sai-host + libsai_client operators on loopback ipc://
// endpoints in a per-test folder. A StateWatcher subscribes to sai-rt's own state stream (as
// sai-host does) from a background thread and keeps every arm-0 sample, so a case can wait on
// observable state and afterwards check what the arm did. Tests assert behaviour only; the
// reaction times are printed as `FAULT_TIMING` lines (scripts/fault-campaign.sh collects them
// over repeats) and never asserted.
#pragma once

#include <signal.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include <gtest/gtest.h>

#include "proto/codec.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace sai::test {

inline const std::string kBin = SAI_BINARY_DIR;
inline const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

inline std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// One arm-0 sample of sai-rt's state stream.
struct Sample {
  std::int64_t servo_ns = 0;
  v1::SafetyState state = v1::SAFETY_DISABLED;
  std::string reason;
  bool estop = false;
  bool link_ok = false;
  bool goal_active = false;
  std::vector<double> q, dq, cmd;
  v1::Pose ee;
  double max_cmd() const {
    double m = 0.0;
    for (double c : cmd) m = std::max(m, std::abs(c));
    return m;
  }
};

class StateWatcher {
 public:
  explicit StateWatcher(const std::string& rt_state_endpoint) {
    sub_.set(zmq::sockopt::subscribe, "");
    sub_.set(zmq::sockopt::linger, 0);
    sub_.set(zmq::sockopt::rcvhwm, 100000);
    sub_.connect(rt_state_endpoint);
    thread_ = std::thread([this] { run(); });
  }
  ~StateWatcher() {
    stop_ = true;
    thread_.join();
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> l(mu_);
    return samples_.size();
  }
  std::vector<Sample> since(std::size_t from) const {
    std::lock_guard<std::mutex> l(mu_);
    if (from >= samples_.size()) return {};
    return {samples_.begin() + static_cast<std::ptrdiff_t>(from), samples_.end()};
  }
  std::optional<Sample> last() const {
    std::lock_guard<std::mutex> l(mu_);
    if (samples_.empty()) return std::nullopt;
    return samples_.back();
  }
  // The first sample at index >= from satisfying pred, waiting up to timeout_s; `idle` runs
  // every ~20 ms while waiting (e.g. to keep a lease alive).
  std::optional<Sample> wait_for(std::size_t from, const std::function<bool(const Sample&)>& pred,
                                 double timeout_s, const std::function<void()>& idle = {},
                                 std::size_t* index = nullptr) const {
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
    std::size_t i = from;
    while (true) {
      {
        std::lock_guard<std::mutex> l(mu_);
        for (; i < samples_.size(); ++i) {
          if (pred(samples_[i])) {
            if (index != nullptr) *index = i;
            return samples_[i];
          }
        }
      }
      if (std::chrono::steady_clock::now() >= end) return std::nullopt;
      if (idle) idle();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

 private:
  void run() {
    while (!stop_) {
      zmq::pollitem_t it[] = {{static_cast<void*>(sub_), 0, ZMQ_POLLIN, 0}};
      zmq::poll(it, 1, std::chrono::milliseconds(50));
      zmq::message_t m;
      while (sub_.recv(m, zmq::recv_flags::dontwait)) {
        auto f = proto::decode(m.data(), m.size());
        if (!f || !f->has_robot_state() || f->robot_state().arms_size() == 0) continue;
        const auto& a = f->robot_state().arms(0);
        Sample s;
        s.servo_ns = static_cast<std::int64_t>(a.servo_stamp_ns());
        s.state = a.state();
        s.reason = a.reason();
        s.estop = a.estop_latched();
        s.link_ok = f->robot_state().host_link_ok();
        s.goal_active = a.goal_active();
        s.q.assign(a.position().begin(), a.position().end());
        s.dq.assign(a.velocity().begin(), a.velocity().end());
        s.cmd.assign(a.command().begin(), a.command().end());
        s.ee = a.ee_pose();
        std::lock_guard<std::mutex> l(mu_);
        samples_.push_back(std::move(s));
      }
    }
  }
  zmq::context_t ctx_{1};
  zmq::socket_t sub_{ctx_, zmq::socket_type::sub};
  mutable std::mutex mu_;
  std::vector<Sample> samples_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Largest joint displacement between two samples.
inline double max_joint_delta(const Sample& a, const Sample& b) {
  double d = 0.0;
  for (std::size_t j = 0; j < a.q.size() && j < b.q.size(); ++j) {
    d = std::max(d, std::abs(a.q[j] - b.q[j]));
  }
  return d;
}

class FaultTest : public ProcessTest {
 protected:
  FaultTest() : ProcessTest("sai_fault") {}
  void TearDown() override {
    op_.reset();
    op2_.reset();
    watcher_.reset();
    ProcessTest::TearDown();
  }

  void start_rt(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a{kBin + "/rt/sai-rt",
                               "--robot",
                               kRobot,
                               "--hal",
                               "sim",
                               "--duration",
                               "120",
                               "--planner",
                               "rmrc",
                               "--state-rate",
                               "500",
                               "--host-endpoint",
                               rt_ep_,
                               "--flight-dump",
                               (dir_ / "flight").string()};
    a.insert(a.end(), extra.begin(), extra.end());
    rt_.start(a, dir_ / "rt.log");
    watcher_ = std::make_unique<StateWatcher>(rt_ep_ + ".state");
  }
  void start_host() {
    host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--listen", op_ep_, "--rt",
                 rt_ep_, "--insecure"},
                dir_ / "host.log");
  }
  client::ClientOptions opts(const std::string& name, const std::string& endpoint = {}) {
    client::ClientOptions o;
    o.endpoint = endpoint.empty() ? op_ep_ : endpoint;
    o.insecure = true;
    o.name = name;
    o.role = v1::ROLE_OPERATOR;
    o.timeout_ms = 3000;
    o.telemetry = false;
    return o;
  }
  std::unique_ptr<client::Client> connect(const client::ClientOptions& o) {
    for (int i = 0; i < 20; ++i) {
      auto c = client::Client::connect(o);
      if (c) return std::move(*c);
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return nullptr;
  }
  // sai-rt + sai-host up, operator `op_` connected with the lease, first state seen.
  void bring_up(const std::vector<std::string>& rt_extra = {}) {
    start_rt(rt_extra);
    start_host();
    op_ = connect(opts("alice"));
    ASSERT_NE(op_, nullptr) << "operator could not connect to sai-host";
    // Ready, and sai-rt hears sai-host (host -> sai-rt is PUB/SUB: a frame sent before the
    // link is up is lost).
    auto ready = watcher_->wait_for(
        0, [](const Sample& s) { return s.state == v1::SAFETY_READY && s.link_ok; }, 20);
    ASSERT_TRUE(ready.has_value()) << "sai-rt never reported the arm Ready with the host link up";
    start_ = *ready;
    auto l = op_->acquire_lease();
    ASSERT_TRUE(l.has_value()) << l.error().message;
  }
  // Keeps the operator's lease alive (RENEW every ~250 ms) while a case waits.
  std::function<void()> keepalive(client::Client* c) {
    return [c, last = std::make_shared<std::int64_t>(0)] {
      const std::int64_t now = mono_ns();
      if (now - *last < 250000000) return;
      *last = now;
      v1::Frame f;
      f.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
      (void)c->send_async(f);
      c->poll_replies(0);
    };
  }
  v1::Frame goal_frame(double dx, double dy, double dz, const Sample& from) {
    v1::Frame f;
    auto* g = f.mutable_goal();
    g->set_arm("arm");
    const auto& p = from.ee.position();
    const auto& q = from.ee.orientation();
    *g->mutable_pose() =
        client::make_pose(p.x() + dx, p.y() + dy, p.z() + dz, q.w(), q.x(), q.y(), q.z());
    return f;
  }
  // Sends a goal 20 cm from where the arm is; returns once the arm moves (command non-zero).
  // first_motion_ns_: a lower bound of the first non-zero command's servo time (the stamp of
  // the last zero-command sample before it) -- the --inject time reference.
  void drive_to_goal(client::Client& c, double dy = 0.2) {
    const auto from = watcher_->last();
    ASSERT_TRUE(from.has_value());
    const std::size_t i0 = watcher_->size();
    auto l = c.acquire_lease();  // (re)new: a VM stall may have let it expire
    ASSERT_TRUE(l.has_value()) << l.error().message;
    auto r = c.request(goal_frame(0.0, dy, 0.0, *from));
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_FALSE(r->has_error()) << r->DebugString();
    std::size_t idx = 0;
    auto moving = watcher_->wait_for(
        i0, [](const Sample& s) { return s.state == v1::SAFETY_ENABLED && s.max_cmd() > 0.0; }, 15,
        keepalive(&c), &idx);
    ASSERT_TRUE(moving.has_value()) << "the arm never started toward the goal";
    const auto hist = watcher_->since(i0);
    first_motion_ns_ = moving->servo_ns;
    for (std::size_t k = 0; k + i0 < idx && k < hist.size(); ++k) {
      if (hist[k].max_cmd() == 0.0) first_motion_ns_ = hist[k].servo_ns;
    }
  }
  // After a reset (or any moment nothing asks for motion): for `seconds` the arm must not
  // move and never be Enabled. Returns the largest joint displacement seen.
  double expect_still(std::size_t from, double seconds, client::Client* keep,
                      const std::string& what) {
    const auto t_end = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(static_cast<int>(seconds * 1000));
    auto idle = keep != nullptr ? keepalive(keep) : std::function<void()>{};
    while (std::chrono::steady_clock::now() < t_end) {
      if (idle) idle();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const auto h = watcher_->since(from);
    EXPECT_GT(h.size(), 10u) << what << ": too few state samples";
    double moved = 0.0;
    bool enabled = false;
    double cmd = 0.0;
    for (const auto& s : h) {
      moved = std::max(moved, max_joint_delta(h.front(), s));
      enabled = enabled || s.state == v1::SAFETY_ENABLED;
      cmd = std::max(cmd, s.max_cmd());
    }
    EXPECT_FALSE(enabled) << what << ": the arm was Enabled with nothing asking for motion";
    EXPECT_LT(cmd, 1e-9) << what << ": non-zero command " << cmd << " rad/s";
    EXPECT_LT(moved, 2e-3) << what << ": the arm moved " << moved << " rad";
    return moved;
  }
  bool send_simple(client::Client& c, v1::Frame f) {
    auto r = c.request(std::move(f));
    return r.has_value() && !r->has_error();
  }
  static v1::Frame reset_frame() {
    v1::Frame f;
    f.mutable_reset();
    return f;
  }
  static v1::Frame estop_frame() {
    v1::Frame f;
    f.mutable_estop();
    return f;
  }
  // The first sample at or after `from` where the arm has come to rest (command zero and
  // measured joint speeds below 1e-2 rad/s).
  std::optional<Sample> wait_stopped(std::size_t from, double timeout_s, std::size_t* idx = nullptr,
                                     client::Client* keep = nullptr) {
    return watcher_->wait_for(
        from,
        [](const Sample& s) {
          double v = 0.0;
          for (double d : s.dq) v = std::max(v, std::abs(d));
          return s.max_cmd() == 0.0 && v < 1e-2;
        },
        timeout_s, keep != nullptr ? keepalive(keep) : std::function<void()>{}, idx);
  }
  static void report(const std::string& name, double reaction_ms, double stop_ms, bool moved) {
    std::printf("FAULT_TIMING case=%s reaction_ms=%.1f stop_ms=%.1f moved_after_reset=%d\n",
                name.c_str(), reaction_ms, stop_ms, moved ? 1 : 0);
    std::fflush(stdout);
  }

  std::unique_ptr<StateWatcher> watcher_;
  std::unique_ptr<client::Client> op_, op2_;
  Sample start_;
  std::int64_t first_motion_ns_ = 0;
};

}  // namespace sai::test
