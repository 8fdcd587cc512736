#include "rt/comms/comms_thread.hpp"

#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <stdexcept>
#include <zmq.hpp>

#include <Eigen/Geometry>

#include "proto/codec.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint.hpp"
#include "proto/limits.hpp"
#include "rt/comms/horizon_wire.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/realtime/latency_histogram.hpp"

namespace sai::rt {

// The obstacle limit is the protocol's (proto/limits.hpp): sai-rt's fixed ObstacleSet must hold
// every set the gateway lets through.
static_assert(kMaxObstacles == proto::kMaxObstaclesPerSet,
              "rt/plan/targets.hpp kMaxObstacles must equal proto::kMaxObstaclesPerSet");

namespace {

constexpr std::size_t kAckRing = 1024;  // pending jog samples per arm, by seq % kAckRing

struct PendingJog {
  std::uint64_t seq = 0;
  std::uint64_t sample_stamp_ns = 0;
};

struct ArmComms {
  std::array<PendingJog, kAckRing> pending{};
  std::uint64_t last_acked = 0;
  std::uint64_t applied_seq = 0;
  std::uint64_t applied_sample_stamp_ns = 0;
  std::uint64_t applied_stamp_ns = 0;
  ServoSnapshot snap{};
  bool have_snap = false;
  GoalPose goal{};
  bool goal_active = false;
  std::uint64_t goal_seq = 0;
  std::uint64_t goal_sample_stamp_ns = 0;
  std::uint64_t goal_received_ns = 0;
};

v1::SafetyState to_wire(SafetyState s) {
  switch (s) {
    case SafetyState::kDisabled:
      return v1::SAFETY_DISABLED;
    case SafetyState::kReady:
      return v1::SAFETY_READY;
    case SafetyState::kEnabled:
      return v1::SAFETY_ENABLED;
    case SafetyState::kHold:
      return v1::SAFETY_HOLD;
    case SafetyState::kFault:
      return v1::SAFETY_FAULT;
  }
  return v1::SAFETY_FAULT;
}

void set_pose(v1::Pose* p, const std::array<double, 3>& pos, const std::array<double, 4>& q) {
  p->mutable_position()->set_x(pos[0]);
  p->mutable_position()->set_y(pos[1]);
  p->mutable_position()->set_z(pos[2]);
  p->mutable_orientation()->set_w(q[0]);
  p->mutable_orientation()->set_x(q[1]);
  p->mutable_orientation()->set_y(q[2]);
  p->mutable_orientation()->set_z(q[3]);
}

void summary_to_wire(const realtime::LatencyHistogram::Summary& s, v1::HistogramSummary* out) {
  out->set_count(s.count);
  out->set_p50_us(s.p50_us);
  out->set_p99_us(s.p99_us);
  out->set_max_us(s.max_us);
  out->set_mean_us(s.mean_us);
}

}  // namespace

struct CommsThread::Impl {
  zmq::context_t ctx{1};
  zmq::socket_t zap{ctx, zmq::socket_type::rep};
  zmq::socket_t sub{ctx, zmq::socket_type::sub};
  zmq::socket_t pub{ctx, zmq::socket_type::pub};
  std::vector<ArmComms> arms;
  std::vector<std::vector<double>> vel_max;  // per arm and joint
  realtime::LatencyHistogram latency{100000};
  bool curve = false;
  std::string host_key;  // Z85 public key of the one admitted host (CURVE)
  // Sequence of the host's stream. One sender is accepted, so one counter: nothing here grows
  // with what a sender chooses to put in its header.
  std::uint64_t last_seq = 0;
  std::uint64_t reports = 0;  // rejections reported on stderr
  std::uint64_t out_seq = 0;
  std::int64_t last_host_ns = 0;
  bool heard_host = false;
  bool host_stale = false;
  v1::Mode mode = v1::MODE_DIRECT;
  PlannedHorizon horizon{};  // popped from a planner thread's queue
};

CommsThread::CommsThread(std::vector<CommsArm> arms, const ServoThread* servo, CommsOptions options)
    : arms_(std::move(arms)), servo_(servo), options_(std::move(options)) {}

CommsThread::~CommsThread() {
  request_stop();
  join();
}

Result<void> CommsThread::start() {
  if (!(options_.state_rate_hz >= 1.0 && options_.state_rate_hz <= 2000.0)) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "--state-rate: " + std::to_string(options_.state_rate_hz) + " Hz is outside 1..2000");
  }
  if (!(options_.host_timeout_ms > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "host timeout must be > 0 ms");
  }
  if (options_.endpoint.empty()) options_.endpoint = proto::default_rt_endpoint();
  auto eps = proto::rt_endpoints(options_.endpoint);
  if (!eps) return std::unexpected(eps.error());
  if (!proto::is_loopback(options_.endpoint) && options_.keys_dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "sai-rt comms: " + options_.endpoint +
                          " is reachable from other machines, and anyone who reaches it could "
                          "drive the robot: a non-loopback tcp:// link needs CURVE "
                          "authentication with the host's key (--rt-keys DIR with DIR/rt.key "
                          "and DIR/host.pub; docs/safety.md), or use the default ipc:// link");
  }
  if (auto d = proto::ensure_private_ipc_dir(options_.endpoint); !d) {
    return make_error(d.error().code, "sai-rt comms: " + d.error().message);
  }
  impl_ = std::make_unique<Impl>();
  impl_->arms.resize(arms_.size());
  for (const auto& a : arms_) {
    std::vector<double> v;
    for (const auto& l : a.model->limits) v.push_back(l.vel_max);
    impl_->vel_max.push_back(std::move(v));
  }
  std::string secret;
  if (!options_.keys_dir.empty()) {
    auto sec = proto::read_curve_secret_key(options_.keys_dir / "rt.key");
    if (!sec) {
      impl_.reset();
      return make_error(sec.error().code, "sai-rt comms: --rt-keys: " + sec.error().message +
                                              " (make the pair with `saictl keygen " +
                                              (options_.keys_dir / "rt").string() + "`)");
    }
    auto host = proto::read_curve_key(options_.keys_dir / "host.pub");
    if (!host) {
      impl_.reset();
      return make_error(host.error().code, "sai-rt comms: --rt-keys: " + host.error().message +
                                               " (copy sai-host's host.pub there; `saictl keygen " +
                                               (options_.keys_dir / "host").string() +
                                               "` makes one)");
    }
    secret = *sec;
    impl_->host_key = *host;
    impl_->curve = true;
  }
  try {
    if (impl_->curve) {
      impl_->zap.bind("inproc://zeromq.zap.01");
      for (auto* s : {&impl_->sub, &impl_->pub}) {
        s->set(zmq::sockopt::curve_server, 1);
        s->set(zmq::sockopt::curve_secretkey, secret);
        s->set(zmq::sockopt::zap_domain, "sai-rt");
      }
    }
    impl_->sub.set(zmq::sockopt::maxmsgsize, proto::kRtLinkMaxMessageBytes);
    impl_->sub.set(zmq::sockopt::subscribe, "");
    impl_->sub.set(zmq::sockopt::rcvhwm, 10000);
    impl_->sub.set(zmq::sockopt::linger, 0);
    impl_->pub.set(zmq::sockopt::linger, 0);
    impl_->pub.set(zmq::sockopt::sndhwm, 1000);
    impl_->sub.bind(eps->first);
    impl_->pub.bind(eps->second);
  } catch (const zmq::error_t& e) {
    impl_.reset();
    return make_error(ErrorCode::kIo, "sai-rt comms: cannot bind " + eps->first + " / " +
                                          eps->second + ": " + e.what() +
                                          "; is another sai-rt running? choose another "
                                          "--host-endpoint");
  }
  thread_ = std::thread([this] { run(); });
  return {};
}

void CommsThread::join() {
  if (thread_.joinable()) thread_.join();
}

const realtime::LatencyHistogram& CommsThread::command_latency() const {
  static const realtime::LatencyHistogram kNotStarted{1};  // start() failed or never ran
  return impl_ ? impl_->latency : kNotStarted;
}

CommsStats CommsThread::stats() const {
  CommsStats s;
  s.frames = frames_.load();
  s.rejected = rejected_.load();
  s.seq_gaps = seq_gaps_.load();
  s.states = states_.load();
  s.goals = goals_.load();
  s.jogs = jogs_.load();
  s.events = events_.load();
  s.link_losses = link_losses_.load();
  s.foreign = foreign_.load();
  return s;
}

void CommsThread::run() noexcept {
  // Whatever goes wrong in here (an exception from ZeroMQ, protobuf or an allocation), the arms
  // are held -- without the event queue -- and the failure is reported; sai-rt then stops
  // (main watches failed()).
  const char* what = nullptr;
  try {
    serve();
    return;
  } catch (const std::exception& e) {
    what = e.what();
    std::fprintf(stderr, "sai-rt: comms thread failed: %s; holding every arm\n", what);
  } catch (...) {
    std::fprintf(stderr, "sai-rt: comms thread failed (unknown exception); holding every arm\n");
  }
  const std::int64_t now = realtime::monotonic_ns();
  for (auto& a : arms_) a.loop->hold_all(now);
  failed_.store(true, std::memory_order_release);
}

void CommsThread::serve() {
  auto& im = *impl_;
  const auto state_period = static_cast<std::int64_t>(1e9 / options_.state_rate_hz);
  const auto stats_period = static_cast<std::int64_t>(1e9 / options_.stats_rate_hz);
  const auto host_timeout = static_cast<std::int64_t>(options_.host_timeout_ms * 1e6);
  std::int64_t next_state = realtime::monotonic_ns();
  std::int64_t next_stats = next_state + stats_period;
  zmq::message_t msg;
  kinematics::ChainState fk;

  auto arm_index = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < arms_.size(); ++i) {
      if (arms_[i].model->name == name) return static_cast<int>(i);
    }
    if (name.empty() && arms_.size() == 1) return 0;
    return -1;
  };
  auto post_all = [&](EventType t, std::int64_t now) {
    for (auto& a : arms_) a.loop->post_event(t, now);  // a full queue counts events_dropped
    events_.fetch_add(1, std::memory_order_relaxed);
  };
  auto hold_all = [&](std::int64_t now) {
    for (auto& a : arms_) a.loop->hold_all(now);
    events_.fetch_add(1, std::memory_order_relaxed);
  };

  // A dropped frame: counted, and the first ones (then every 1000th) named on stderr.
  auto reject = [&](const std::string& why) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    if (im.reports < 20 || im.reports % 1000 == 0) {
      std::fprintf(stderr, "sai-rt comms: dropped a frame from the host link: %s\n", why.c_str());
    }
    ++im.reports;
  };
  // ZAP (RFC 27) for the CURVE link: only the host's key completes the handshake.
  auto serve_zap = [&] {
    std::vector<zmq::message_t> parts;
    while (true) {
      zmq::message_t m;
      if (!im.zap.recv(m, zmq::recv_flags::dontwait)) break;
      parts.clear();
      parts.push_back(std::move(m));
      while (parts.back().more()) {
        zmq::message_t p;
        if (!im.zap.recv(p, zmq::recv_flags::none)) break;
        parts.push_back(std::move(p));
      }
      std::string status = "400", text = "not the host's key", user;
      if (parts.size() >= 7 && parts[5].to_string() == "CURVE" && parts[6].size() == 32) {
        char z85[41] = {};
        zmq_z85_encode(z85, static_cast<const std::uint8_t*>(parts[6].data()), 32);
        if (im.host_key == z85) {
          status = "200";
          text = "OK";
          user = z85;
        }
      }
      if (status != "200") {
        foreign_.fetch_add(1, std::memory_order_relaxed);
        reject("CURVE handshake from a key that is not --rt-keys host.pub");
      }
      const std::string version = !parts.empty() ? parts[0].to_string() : "1.0";
      const std::string id = parts.size() > 1 ? parts[1].to_string() : "";
      im.zap.send(zmq::buffer(version), zmq::send_flags::sndmore);
      im.zap.send(zmq::buffer(id), zmq::send_flags::sndmore);
      im.zap.send(zmq::buffer(status), zmq::send_flags::sndmore);
      im.zap.send(zmq::buffer(text), zmq::send_flags::sndmore);
      im.zap.send(zmq::buffer(user), zmq::send_flags::sndmore);
      im.zap.send(zmq::str_buffer(""), zmq::send_flags::none);
    }
  };

  // The fields the gateway validates, validated again (defence in depth); a message when bad.
  auto invalid = [&](const v1::Frame& f) -> std::optional<std::string> {
    auto arm_known = [&](const std::string& name) -> std::optional<std::string> {
      if (arm_index(name) >= 0) return std::nullopt;
      return std::string(proto::body_name(f)) + ": unknown arm '" + name + "'";
    };
    switch (f.body_case()) {
      case v1::Frame::kTeleop:
      case v1::Frame::kGoal: {
        const bool teleop = f.body_case() == v1::Frame::kTeleop;
        const auto& pose = teleop ? f.teleop().pose() : f.goal().pose();
        const std::string what = teleop ? "teleop.pose" : "goal.pose";
        if (auto e = arm_known(teleop ? f.teleop().arm() : f.goal().arm())) return e;
        if (auto e = proto::check_orientation(pose, what)) return e->message();
        if (options_.workspace) {
          if (auto e = proto::check_position(pose, what, *options_.workspace,
                                             "robot " + options_.robot_name + " (robot YAML)")) {
            return e->message();
          }
        }
        return std::nullopt;
      }
      case v1::Frame::kJog: {
        if (auto e = arm_known(f.jog().arm())) return e;
        const int idx = arm_index(f.jog().arm());
        if (auto e = proto::check_jog(f.jog(), im.vel_max[static_cast<std::size_t>(idx)])) {
          return e->message();
        }
        return std::nullopt;
      }
      case v1::Frame::kObstacles:
        if (!f.obstacles().arm().empty()) {
          if (auto e = arm_known(f.obstacles().arm())) return e;
        }
        if (auto e = proto::check_obstacles(f.obstacles())) return e->message();
        return std::nullopt;
      case v1::Frame::kSetMode:
        if (auto e = proto::check_mode(f.set_mode().mode())) return e->message();
        return std::nullopt;
      case v1::Frame::kTare:
        if (!f.tare().arm().empty()) {
          if (auto e = arm_known(f.tare().arm())) return e;
        }
        return std::nullopt;
      default:
        return std::nullopt;
    }
  };

  auto handle = [&](const v1::Frame& f, std::int64_t now) {
    if (f.header().source() != proto::kHostSource) {
      foreign_.fetch_add(1, std::memory_order_relaxed);
      reject("header.source '" + f.header().source().substr(0, 64) + "' is not '" +
             proto::kHostSource + "'");
      return;
    }
    frames_.fetch_add(1, std::memory_order_relaxed);
    im.last_host_ns = now;
    im.heard_host = true;
    if (im.host_stale) im.host_stale = false;  // link back; arms stay in Hold until a reset
    // A restarted host counts from 1 again: only a forward jump is loss.
    if (im.last_seq != 0 && f.header().seq() > im.last_seq + 1) {
      seq_gaps_.fetch_add(f.header().seq() - im.last_seq - 1, std::memory_order_relaxed);
    }
    im.last_seq = f.header().seq();
    if (auto why = invalid(f)) {
      reject(*why);
      return;
    }
    switch (f.body_case()) {
      case v1::Frame::kHeartbeat:
        break;
      case v1::Frame::kTeleop:
      case v1::Frame::kGoal: {
        const bool teleop = f.body_case() == v1::Frame::kTeleop;
        const auto& name = teleop ? f.teleop().arm() : f.goal().arm();
        const auto& pose = teleop ? f.teleop().pose() : f.goal().pose();
        const int idx = arm_index(name);
        if (idx < 0 || arms_[static_cast<std::size_t>(idx)].planner == nullptr) {
          rejected_.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        GoalPose g;
        g.position = {pose.position().x(), pose.position().y(), pose.position().z()};
        Eigen::Quaterniond q(pose.orientation().w(), pose.orientation().x(), pose.orientation().y(),
                             pose.orientation().z());
        if (q.norm() < 1e-6) {
          rejected_.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        q.normalize();
        g.orientation = {q.w(), q.x(), q.y(), q.z()};
        g.stamp_ns = now;
        g.seq = teleop ? f.teleop().sample_seq() : f.header().seq();
        auto& ac = im.arms[static_cast<std::size_t>(idx)];
        ac.goal = g;
        ac.goal_active = true;
        ac.goal_seq = g.seq;
        ac.goal_sample_stamp_ns = teleop ? f.teleop().sample_stamp_ns() : f.header().stamp_ns();
        ac.goal_received_ns = static_cast<std::uint64_t>(now);
        arms_[static_cast<std::size_t>(idx)].planner->submit_goal(g);
        goals_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      case v1::Frame::kJog: {
        const int idx = arm_index(f.jog().arm());
        if (idx < 0 ||
            f.jog().velocity_size() != arms_[static_cast<std::size_t>(idx)].model->chain.dof()) {
          rejected_.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        Setpoint sp;
        for (int j = 0; j < f.jog().velocity_size(); ++j) sp.velocity[j] = f.jog().velocity(j);
        sp.stamp_ns = now;
        sp.seq = f.jog().sample_seq();
        auto& ac = im.arms[static_cast<std::size_t>(idx)];
        ac.pending[sp.seq % kAckRing] = {sp.seq, f.jog().sample_stamp_ns()};
        arms_[static_cast<std::size_t>(idx)].loop->submit_setpoint(sp);
        jogs_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      case v1::Frame::kObstacles: {
        ObstacleSet set;
        const auto& os = f.obstacles();
        set.count = std::min(os.obstacles_size(), kMaxObstacles);  // <= 32: checked above
        for (int i = 0; i < set.count; ++i) {
          const auto& o = os.obstacles(i);
          auto& d = set.items[static_cast<std::size_t>(i)];
          d.id = o.id();
          d.shape = static_cast<ObstacleShape>(o.shape());
          d.position = {o.pose().position().x(), o.pose().position().y(), o.pose().position().z()};
          if (o.pose().has_orientation()) {
            d.orientation = {o.pose().orientation().w(), o.pose().orientation().x(),
                             o.pose().orientation().y(), o.pose().orientation().z()};
          }
          d.size = {o.size().x(), o.size().y(), o.size().z()};
          d.velocity = {o.velocity().x(), o.velocity().y(), o.velocity().z()};
        }
        set.stamp_ns = now;
        set.seq = f.header().seq();
        const int idx = os.arm().empty() ? -1 : arm_index(os.arm());  // known: checked above
        for (std::size_t i = 0; i < arms_.size(); ++i) {
          if ((idx < 0 || static_cast<std::size_t>(idx) == i) && arms_[i].planner != nullptr) {
            arms_[i].planner->submit_obstacles(set);
          }
        }
        break;
      }
      case v1::Frame::kEstop:
        // No queue in between: the sticky atomic is read by the servo loop every cycle.
        for (auto& a : arms_) a.loop->request_estop(now);
        events_.fetch_add(1, std::memory_order_relaxed);
        break;
      case v1::Frame::kReset:
        post_all(EventType::kReset, now);
        break;
      case v1::Frame::kHold:
        hold_all(now);
        break;
      case v1::Frame::kCancelGoal: {
        const auto& arm = f.cancel_goal().arm();
        const int idx = arm.empty() ? -1 : arm_index(arm);
        if (!arm.empty() && idx < 0) {
          rejected_.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        for (std::size_t i = 0; i < arms_.size(); ++i) {
          if (idx < 0 || static_cast<std::size_t>(idx) == i) arms_[i].loop->cancel_goals(now);
        }
        events_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      case v1::Frame::kTare: {
        const int idx = f.tare().arm().empty() ? -1 : arm_index(f.tare().arm());  // checked
        for (std::size_t i = 0; i < arms_.size(); ++i) {
          if (idx < 0 || static_cast<std::size_t>(idx) == i) arms_[i].loop->request_tare(now);
        }
        events_.fetch_add(1, std::memory_order_relaxed);
        break;
      }
      case v1::Frame::kSetMode:
        im.mode = f.set_mode().mode();
        break;
      default:
        rejected_.fetch_add(1, std::memory_order_relaxed);
        break;
    }
  };

  auto publish = [&](v1::Frame& f) {
    proto::stamp(f, "sai-rt", ++im.out_seq);
    const std::string s = proto::encode(f);
    try {
      (void)im.pub.send(zmq::buffer(s), zmq::send_flags::dontwait);
    } catch (const zmq::error_t&) {
    }
  };

  while (!stop_.load(std::memory_order_acquire)) {
    if (inject_failure_.exchange(false)) throw std::runtime_error("injected failure (test hook)");
    std::int64_t now = realtime::monotonic_ns();
    // Receive everything queued, then wait at most 1 ms.
    try {
      zmq::pollitem_t items[] = {{static_cast<void*>(im.sub), 0, ZMQ_POLLIN, 0},
                                 {static_cast<void*>(im.zap), 0, ZMQ_POLLIN, 0}};
      zmq::poll(items, im.curve ? 2 : 1, std::chrono::milliseconds(1));
      if (im.curve) serve_zap();
      while (im.sub.recv(msg, zmq::recv_flags::dontwait)) {
        now = realtime::monotonic_ns();
        if (im.curve) {
          const char* uid = zmq_msg_gets(msg.handle(), "User-Id");
          if (uid == nullptr || im.host_key != uid) {
            foreign_.fetch_add(1, std::memory_order_relaxed);
            reject("CURVE User-Id is not the host's key");
            continue;
          }
        }
        auto f = proto::decode(msg.data(), msg.size(), proto::kRtLinkMaxMessageBytes);
        if (!f) {
          reject(f.error().message());
          continue;
        }
        handle(*f, now);
      }
    } catch (const zmq::error_t&) {
      if (stop_.load()) break;
    }
    now = realtime::monotonic_ns();

    // Snapshots: the applied jog samples, matched by sequence number.
    for (std::size_t i = 0; i < arms_.size(); ++i) {
      auto& ac = im.arms[i];
      if (!arms_[i].loop->latest_snapshot(ac.snap)) continue;
      ac.have_snap = true;
      const std::uint64_t s = ac.snap.setpoint_seq;
      if (s != 0 && s != ac.last_acked) {
        ac.last_acked = s;
        const auto& p = ac.pending[s % kAckRing];
        if (p.seq == s && p.sample_stamp_ns != 0) {
          ac.applied_seq = s;
          ac.applied_sample_stamp_ns = p.sample_stamp_ns;
          ac.applied_stamp_ns = static_cast<std::uint64_t>(ac.snap.stamp_ns);
          im.latency.record_ns(ac.snap.stamp_ns - static_cast<std::int64_t>(p.sample_stamp_ns));
        }
      }
    }

    // Planned horizons (issue 19 §2): whatever the planner threads queued, oldest first.
    for (std::size_t i = 0; i < arms_.size(); ++i) {
      if (arms_[i].planner == nullptr) continue;
      while (arms_[i].planner->pop_horizon(im.horizon)) {
        v1::Frame f;
        horizon_to_wire(im.horizon, arms_[i].model->name, arms_[i].planner->planner_name(),
                        *f.mutable_plan_horizon());
        publish(f);
      }
    }

    // Link loss: hold every arm once.
    if (im.heard_host && !im.host_stale && now - im.last_host_ns > host_timeout) {
      im.host_stale = true;
      link_losses_.fetch_add(1, std::memory_order_relaxed);
      hold_all(now);
    }

    if (now >= next_state) {
      next_state += state_period;
      if (next_state < now) next_state = now + state_period;
      v1::Frame f;
      auto* rs = f.mutable_robot_state();
      rs->set_robot(options_.robot_name);
      rs->set_host_link_ok(im.heard_host && !im.host_stale);
      rs->set_mode(im.mode);
      for (std::size_t i = 0; i < arms_.size(); ++i) {
        const auto& ac = im.arms[i];
        if (!ac.have_snap) continue;
        const auto& sn = ac.snap;
        auto* a = rs->add_arms();
        a->set_arm(arms_[i].model->name);
        a->set_state(to_wire(sn.state));
        a->set_reason(to_string(sn.reason));
        a->set_reason_code(static_cast<std::uint32_t>(sn.reason));
        a->set_estop_latched(sn.estop_latched);
        for (int j = 0; j < sn.dof; ++j) {
          a->add_position(sn.position[j]);
          a->add_velocity(sn.velocity[j]);
          a->add_command(sn.command[j]);
        }
        arms_[i].model->chain.forward(
            std::span<const double>(sn.position.data(), static_cast<std::size_t>(sn.dof)), fk);
        const Eigen::Quaterniond q(fk.ee.linear());
        const Eigen::Vector3d t = fk.ee.translation();
        set_pose(a->mutable_ee_pose(), {t.x(), t.y(), t.z()}, {q.w(), q.x(), q.y(), q.z()});
        for (int k = 0; k < 6; ++k) a->add_wrench(sn.wrench[static_cast<std::size_t>(k)]);
        a->set_ft_valid(sn.ft_valid);
        if (sn.weight_valid) {
          a->set_held_mass_g(sn.held_mass_g);
          a->set_tare_g(sn.tare_g);
          a->set_flow_gps(sn.flow_gps);
        }
        if (i < options_.liquid_realtime_factor.size() && options_.liquid_realtime_factor[i]) {
          a->set_liquid_realtime_factor(options_.liquid_realtime_factor[i]());
        }
        if (i < options_.liquid_truth.size() && options_.liquid_truth[i]) {
          const hal::SimLiquidTruth truth = options_.liquid_truth[i]();
          a->set_twin_poured_g(truth.receiver_g);
          a->set_twin_spilled_g(truth.spilled_g);
        }
        a->set_cycle(sn.cycle);
        a->set_servo_stamp_ns(static_cast<std::uint64_t>(sn.stamp_ns));
        a->set_applied_seq(ac.applied_seq);
        a->set_applied_sample_stamp_ns(ac.applied_sample_stamp_ns);
        a->set_applied_stamp_ns(ac.applied_stamp_ns);
        a->set_plan_seq(sn.plan_seq);
        if (arms_[i].planner != nullptr) {
          const PlannerStats ps = arms_[i].planner->stats();
          a->set_plan_status(to_string(ps.last_status));
          a->set_plan_failure(ps.last_failure);
          a->set_plan_failures(ps.failures);
        }
        // A goal is active until the servo loop clears it (e-stop, fault, hold, reset, cancel, a
        // newer jog): motion authority, docs/safety.md.
        const bool goal_active =
            ac.goal_active && static_cast<std::int64_t>(ac.goal_received_ns) >= sn.goal_floor_ns;
        a->set_goal_active(goal_active);
        a->set_events_dropped(sn.counters.events_dropped);
        a->set_plan_goal_seq(sn.plan_goal_seq);
        if (goal_active) {
          set_pose(a->mutable_goal(), ac.goal.position, ac.goal.orientation);
          a->set_goal_seq(ac.goal_seq);
          a->set_goal_sample_stamp_ns(ac.goal_sample_stamp_ns);
          a->set_goal_received_stamp_ns(ac.goal_received_ns);
        }
      }
      publish(f);
      states_.fetch_add(1, std::memory_order_relaxed);
    }

    if (now >= next_stats) {
      next_stats = now + stats_period;
      v1::Frame f;
      auto* ts = f.mutable_timing();
      if (servo_ != nullptr) {
        ts->set_servo_cycles(servo_->cycles());
        ts->set_servo_overruns(servo_->overruns());
      }
      for (const auto& a : arms_) {
        if (a.planner == nullptr) continue;
        const auto ps = a.planner->stats();
        ts->set_planner_plans(ts->planner_plans() + ps.plans);
        ts->set_planner_failures(ts->planner_failures() + ps.failures);
        ts->set_planner_missed_deadlines(ts->planner_missed_deadlines() + ps.missed_deadlines);
      }
      summary_to_wire(im.latency.summary(), ts->mutable_command_latency());
      ts->set_frames_received(frames_.load());
      ts->set_frames_rejected(rejected_.load());
      ts->set_seq_gaps(seq_gaps_.load());
      ts->set_states_published(states_.load());
      ts->set_jogs_received(jogs_.load());
      ts->set_goals_received(goals_.load());
      publish(f);
    }
  }
}

}  // namespace sai::rt
