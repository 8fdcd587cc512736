#include "host/gateway/gateway_core.hpp"

#include <algorithm>
#include <cmath>

#include "proto/command_checks.hpp"

namespace sai::host {

namespace {

v1::Frame ok_reply(const std::string& detail = {}) {
  v1::Frame f;
  f.mutable_ok()->set_detail(detail);
  return f;
}

std::string fmt3(double x, double y, double z) {
  char b[96];
  std::snprintf(b, sizeof(b), "(%.3f, %.3f, %.3f)", x, y, z);
  return b;
}

}  // namespace

GatewayCore::GatewayCore(GatewayConfig config, const robot::RobotModel& model)
    : config_(std::move(config)), robot_(model.name) {
  auto it = config_.workspace.find(model.name);
  if (it != config_.workspace.end()) workspace_ = it->second;
  for (const auto& a : model.arms) {
    GatewayArm g;
    g.name = a.name;
    g.dof = a.chain.dof();
    for (const auto& l : a.limits) g.vel_max.push_back(l.vel_max);
    arms_.push_back(std::move(g));
  }
}

int GatewayCore::arm_index(const std::string& name) const {
  for (std::size_t i = 0; i < arms_.size(); ++i) {
    if (arms_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::int64_t GatewayCore::lease_deadline_ns() const {
  if (pour_ && pour_->autonomous()) {
    // A dropout during a pour continues the pour (it needs no operator): issue 16 §3.
    const auto& s = pour_->settings();
    return lease_expires_ns_ +
           static_cast<std::int64_t>((s.max_pour_s + s.tilt_back_timeout_s + s.settle_s) * 1e9);
  }
  if (shared_ && shared_->autonomy_active()) {
    return lease_expires_ns_ + static_cast<std::int64_t>(shared_->config().max_autonomy_s * 1e9);
  }
  return lease_expires_ns_;
}

bool GatewayCore::holds_lease(const std::string& id, std::int64_t now_ns) const {
  return lease_holder_ && *lease_holder_ == id && now_ns <= lease_deadline_ns();
}

void GatewayCore::end_shared(std::vector<v1::Frame>* to_rt) {
  if (!shared_ || !shared_->active()) return;
  shared_->end();
  mode_ = v1::MODE_DIRECT;
  if (to_rt != nullptr) {
    v1::Frame m;
    m.mutable_set_mode()->set_mode(v1::MODE_DIRECT);
    to_rt->push_back(std::move(m));
  }
  v1::Frame st;
  *st.mutable_skill_status() = shared_->status();
  telemetry_.push_back(std::move(st));
}

void GatewayCore::cancel_all_goals(std::vector<v1::Frame>& to_rt) {
  if (pour_) pour_->abort("lease-lost", last_now_ns_);  // no task outlives its operator's lease
  v1::Frame c;
  c.mutable_cancel_goal();  // empty arm: every arm
  to_rt.push_back(std::move(c));
}

std::optional<std::string> GatewayCore::outside_workspace(const v1::Pose& p,
                                                          const std::string& what) const {
  const auto& v = p.position();
  if (workspace_.contains(v.x(), v.y(), v.z())) return std::nullopt;
  return what + " " + fmt3(v.x(), v.y(), v.z()) + " m is outside the workspace " +
         fmt3(workspace_.min[0], workspace_.min[1], workspace_.min[2]) + " .. " +
         fmt3(workspace_.max[0], workspace_.max[1], workspace_.max[2]) + " of " + robot_ +
         " (config/host/gateway.yaml)";
}

void GatewayCore::drain_replies(std::vector<std::pair<std::string, v1::Frame>>& out) {
  for (auto& r : replies_) out.push_back(std::move(r));
  replies_.clear();
}

void GatewayCore::drain_telemetry(std::vector<v1::Frame>& to_ops) {
  for (auto& f : telemetry_) to_ops.push_back(std::move(f));
  telemetry_.clear();
}

v1::Frame GatewayCore::set_mode(ClientRecord& c, const v1::Frame& f,
                                std::vector<v1::Frame>& to_rt) {
  using E = v1::Error;
  auto err = [&](E::Code code, const std::string& msg) {
    return error_reply(c, proto::wire_error(code, msg));
  };
  const auto& sm = f.set_mode();
  const auto m = sm.mode();
  if (m != v1::MODE_DIRECT && m != v1::MODE_SHARED && m != v1::MODE_AUTONOMOUS) {
    return err(E::OUT_OF_RANGE, "set_mode.mode must be DIRECT, SHARED or AUTONOMOUS");
  }
  if (m == v1::MODE_AUTONOMOUS) {
    return err(E::UNSUPPORTED,
               "MODE_AUTONOMOUS is not available in this version; use DIRECT or "
               "SHARED");
  }
  if (m == v1::MODE_DIRECT) {
    end_shared(nullptr);
    mode_ = m;
    to_rt.push_back(f);
    return ok_reply();
  }
  if (!shared_) {
    return err(E::UNSUPPORTED,
               "MODE_SHARED needs skill models: start sai-host with --skills DIR "
               "(trained by `sai-host skills train`)");
  }
  const std::string arm = sm.arm().empty() ? arms_.front().name : sm.arm();
  if (arm_index(arm) < 0) {
    std::string known;
    for (const auto& a : arms_) known += (known.empty() ? "" : ", ") + a.name;
    return err(E::UNKNOWN_ARM,
               "set_mode.arm: unknown arm '" + arm + "'; " + robot_ + " has: " + known);
  }
  Eigen::Vector3d origin;
  if (sm.has_skill_origin()) {
    origin = {sm.skill_origin().x(), sm.skill_origin().y(), sm.skill_origin().z()};
    v1::Pose op;
    *op.mutable_position() = sm.skill_origin();
    if (auto e = outside_workspace(op, "set_mode.skill_origin")) return err(E::OUT_OF_RANGE, *e);
  } else {
    const v1::ArmState* st = nullptr;
    if (rt_state_) {
      for (const auto& a : rt_state_->arms()) {
        if (a.arm() == arm) st = &a;
      }
    }
    if (st == nullptr) {
      return err(E::RT_UNAVAILABLE, "set_mode: no state of arm '" + arm +
                                        "' from sai-rt yet to "
                                        "anchor the skill frame; retry, or send skill_origin");
    }
    origin = {st->ee_pose().position().x(), st->ee_pose().position().y(),
              st->ee_pose().position().z()};
  }
  const int dim = shared_->skill_dim();
  const std::string plane = !sm.plane().empty() ? sm.plane()
                            : dim == 3          ? std::string("xyz")
                                                : shared_->config().plane;
  const double scale = sm.scale() != 0.0 ? sm.scale() : shared_->config().scale;
  auto frame = make_skill_frame(plane, origin, scale, dim);
  if (!frame) return err(E::OUT_OF_RANGE, "set_mode: " + frame.error().message);
  shared_->begin(arm, std::move(*frame));
  mode_ = m;
  to_rt.push_back(f);
  return ok_reply("shared mode on arm '" + arm + "', skill plane " + plane);
}

bool GatewayCore::rt_link_ok(std::int64_t now_ns) const {
  return rt_last_ns_ != 0 &&
         now_ns - rt_last_ns_ <= static_cast<std::int64_t>(config_.rt_timeout_ms * 1e6);
}

const ClientRecord* GatewayCore::client(const std::string& id) const {
  auto it = clients_.find(id);
  return it == clients_.end() ? nullptr : &it->second;
}

v1::Frame GatewayCore::error_reply(ClientRecord& c, v1::Error e) {
  ++c.errors;
  ++c.errors_by_code[static_cast<int>(e.code())];
  if (e.code() == v1::Error::RATE_LIMITED) ++c.rate_limited;
  v1::Frame f;
  *f.mutable_error() = std::move(e);
  return f;
}

v1::Frame GatewayCore::on_request(const std::string& id, const PeerCredentials& peer,
                                  const void* data, std::size_t size, std::int64_t now_ns,
                                  std::vector<v1::Frame>& to_rt) {
  auto it = clients_.find(id);
  if (it != clients_.end() && it->second.peer.user_id != peer.user_id) {
    // Another key on a known routing id (a reconnect with a chosen ZMQ_ROUTING_ID): nothing of
    // the old session carries over, least of all its role and lease.
    if (lease_holder_ && *lease_holder_ == id) {
      lease_holder_.reset();
      end_shared(&to_rt);
      v1::Frame h;
      h.mutable_hold();
      to_rt.push_back(h);
    }
    clients_.erase(it);
    it = clients_.end();
  }
  if (it == clients_.end()) {
    if (static_cast<int>(clients_.size()) >= config_.max_sessions) {
      // Full: evict the longest-silent client that does not hold the lease.
      auto victim = clients_.end();
      for (auto c = clients_.begin(); c != clients_.end(); ++c) {
        if (lease_holder_ && *lease_holder_ == c->first) continue;
        if (victim == clients_.end() || c->second.last_seen_ns < victim->second.last_seen_ns)
          victim = c;
      }
      if (victim != clients_.end()) clients_.erase(victim);
    }
    ClientRecord rec;
    rec.tokens = config_.request_burst;
    rec.last_refill_ns = now_ns;
    rec.last_sample_ns.assign(arms_.size(), 0);
    rec.sample_tokens.assign(arms_.size(), 0.0);
    rec.peer = peer;
    it = clients_.emplace(id, std::move(rec)).first;
  }
  ClientRecord& c = it->second;
  ++c.requests;
  c.last_seen_ns = now_ns;
  last_now_ns_ = now_ns;

  // Rate limit (token bucket), before any parsing work.
  c.tokens =
      std::min(config_.request_burst, c.tokens + static_cast<double>(now_ns - c.last_refill_ns) *
                                                     1e-9 * config_.requests_per_s);
  c.last_refill_ns = now_ns;
  if (c.tokens < 1.0) {
    return error_reply(
        c, proto::wire_error(v1::Error::RATE_LIMITED,
                             "more than " + std::to_string(config_.requests_per_s) +
                                 " requests/s (burst " + std::to_string(config_.request_burst) +
                                 "); slow down"));
  }
  c.tokens -= 1.0;

  auto f = proto::decode(data, size, config_.max_frame_bytes);
  if (!f) {
    if (f.error().code() == v1::Error::MALFORMED || f.error().code() == v1::Error::TOO_LARGE)
      ++malformed_;
    return error_reply(c, f.error());
  }
  v1::Frame reply = dispatch(id, c, *f, now_ns, to_rt);
  // Any accepted request from the lease holder renews the lease (silence expires it).
  if (!reply.has_error() && holds_lease(id, now_ns)) {
    lease_expires_ns_ = now_ns + static_cast<std::int64_t>(config_.lease_timeout_s * 1e9);
  }
  return reply;
}

v1::Frame GatewayCore::dispatch(const std::string& id, ClientRecord& c, const v1::Frame& f,
                                std::int64_t now_ns, std::vector<v1::Frame>& to_rt) {
  using E = v1::Error;
  auto err = [&](E::Code code, const std::string& msg) {
    return error_reply(c, proto::wire_error(code, msg));
  };
  if (f.body_case() == v1::Frame::kHello) {
    const auto& h = f.hello();
    if (h.role() != v1::ROLE_OBSERVER && h.role() != v1::ROLE_OPERATOR) {
      return err(E::OUT_OF_RANGE, "hello.role must be ROLE_OBSERVER or ROLE_OPERATOR");
    }
    if (h.role() == v1::ROLE_OPERATOR && c.peer.max_role != v1::ROLE_OPERATOR) {
      return err(E::NOT_PERMITTED,
                 "hello.role: this client's key is an observer key (KEYS/clients/observers/ or "
                 "the old flat KEYS/clients/); hello as ROLE_OBSERVER, or have the robot's "
                 "administrator move its .pub to KEYS/clients/operators/");
    }
    if (h.client_name().empty() || h.client_name().size() > 64) {
      return err(E::OUT_OF_RANGE, "hello.client_name must be 1..64 characters, got " +
                                      std::to_string(h.client_name().size()));
    }
    c.hello = true;
    c.name = h.client_name();
    c.role = h.role();
    v1::Frame r;
    auto* w = r.mutable_welcome();
    w->set_session_id(std::to_string(++session_counter_));
    w->set_robot(robot_);
    for (const auto& a : arms_) w->add_arms(a.name);
    w->set_lease_timeout_s(config_.lease_timeout_s);
    w->set_server_version(proto::kProtocolVersion);
    return r;
  }
  if (!c.hello) return err(E::NO_SESSION, "send hello first (client name, version, role)");

  auto need_lease = [&]() -> std::optional<v1::Frame> {
    if (c.role != v1::ROLE_OPERATOR) {
      return err(E::NOT_PERMITTED, std::string(proto::body_name(f)) +
                                       " is an operator action; this session is an observer");
    }
    if (holds_lease(id, now_ns)) return std::nullopt;
    if (lease_holder_ && now_ns <= lease_deadline_ns()) {
      return err(E::LEASE_HELD, "the control lease is held by '" + clients_[*lease_holder_].name +
                                    "'; wait for its release");
    }
    return err(E::NO_LEASE, std::string(proto::body_name(f)) +
                                " needs the control lease; acquire it first (saictl lease)");
  };
  auto check_pose = [&](const v1::Pose& p, const std::string& what) -> std::optional<v1::Frame> {
    const auto& q = p.orientation();
    const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    if (!p.has_orientation() || std::abs(n - 1.0) > 0.1) {
      return err(E::OUT_OF_RANGE, what + ".orientation has norm " + std::to_string(n) +
                                      "; send a unit quaternion (w, x, y, z)");
    }
    if (auto e = outside_workspace(p, what + ".position")) return err(E::OUT_OF_RANGE, *e);
    return std::nullopt;
  };
  auto check_arm = [&](const std::string& name, int& idx) -> std::optional<v1::Frame> {
    idx = arm_index(name);
    if (idx >= 0) return std::nullopt;
    std::string known;
    for (const auto& a : arms_) known += (known.empty() ? "" : ", ") + a.name;
    return err(E::UNKNOWN_ARM, "unknown arm '" + name + "'; " + robot_ + " has: " + known);
  };
  auto check_rate = [&](int idx) -> std::optional<v1::Frame> {
    // Token bucket per client and arm: teleop_max_rate_hz sustained, bursts of 250 ms of
    // samples (queued samples arrive together after a stall of the sender, the network or this
    // process).
    auto& b = c.sample_tokens[static_cast<std::size_t>(idx)];
    auto& last = c.last_sample_ns[static_cast<std::size_t>(idx)];
    const double depth = std::max(20.0, 0.25 * config_.teleop_max_rate_hz);
    b = last == 0 ? depth
                  : std::min(depth, b + static_cast<double>(now_ns - last) * 1e-9 *
                                            config_.teleop_max_rate_hz);
    last = now_ns;
    if (b < 1.0) {
      return err(E::RATE_LIMITED, "samples for arm '" + arms_[static_cast<std::size_t>(idx)].name +
                                      "' faster than teleop_max_rate_hz = " +
                                      std::to_string(config_.teleop_max_rate_hz) + "; drop some");
    }
    b -= 1.0;
    return std::nullopt;
  };

  switch (f.body_case()) {
    case v1::Frame::kLease: {
      const auto a = f.lease().action();
      const bool expired = !lease_holder_ || now_ns > lease_deadline_ns();
      if (a == v1::LeaseRequest::ACQUIRE || a == v1::LeaseRequest::RENEW) {
        if (c.role != v1::ROLE_OPERATOR) {
          return err(E::NOT_PERMITTED,
                     "observers cannot take the control lease; hello as operator");
        }
        if (!expired && *lease_holder_ != id) {
          return err(E::LEASE_HELD, "the control lease is held by '" +
                                        clients_[*lease_holder_].name + "'; wait for its release");
        }
        if (a == v1::LeaseRequest::RENEW && expired) {
          return err(E::NO_LEASE, "no lease to renew (expired or never acquired); acquire it");
        }
        // A new holder never inherits a goal: whatever was being driven is cancelled.
        if (!holds_lease(id, now_ns)) cancel_all_goals(to_rt);
        lease_holder_ = id;
        lease_expires_ns_ = now_ns + static_cast<std::int64_t>(config_.lease_timeout_s * 1e9);
      } else if (a == v1::LeaseRequest::RELEASE) {
        if (holds_lease(id, now_ns)) {
          lease_holder_.reset();
          end_shared(&to_rt);
          cancel_all_goals(to_rt);
          v1::Frame h;
          h.mutable_hold();
          to_rt.push_back(h);
        }
      } else {
        return err(E::OUT_OF_RANGE, "lease.action must be ACQUIRE, RENEW or RELEASE");
      }
      v1::Frame r;
      auto* lr = r.mutable_lease_reply();
      lr->set_held(holds_lease(id, now_ns));
      lr->set_holder(lease_holder_ ? clients_[*lease_holder_].name : "");
      lr->set_expires_in_s(lease_holder_ ? static_cast<double>(lease_deadline_ns() - now_ns) * 1e-9
                                         : 0.0);
      return r;
    }
    case v1::Frame::kStatusRequest: {
      v1::Frame r;
      *r.mutable_status() = status(now_ns);
      return r;
    }
    case v1::Frame::kParamGet:
    case v1::Frame::kParamSet: {
      const bool set = f.body_case() == v1::Frame::kParamSet;
      const std::string& name = set ? f.param_set().name() : f.param_get().name();
      double* p = nullptr;
      double lo = 0, hi = 0;
      if (name == "lease_timeout_s") {
        p = &config_.lease_timeout_s;
        lo = 0.05;
        hi = 60;
      } else if (name == "teleop_max_rate_hz") {
        p = &config_.teleop_max_rate_hz;
        lo = 1;
        hi = 20000;
      } else if (name == "requests_per_s") {
        p = &config_.requests_per_s;
        lo = 1;
        hi = 100000;
      } else if (name == "heartbeat_hz") {
        p = &config_.heartbeat_hz;
        lo = 10;
        hi = 1000;
      }
      if (p == nullptr) {
        return err(E::UNKNOWN_PARAM, "unknown parameter '" + name +
                                         "'; known: lease_timeout_s, teleop_max_rate_hz, "
                                         "requests_per_s, heartbeat_hz");
      }
      if (set) {
        if (auto e = need_lease()) return *e;
        const double v = f.param_set().value();
        if (v < lo || v > hi) {
          return err(E::OUT_OF_RANGE, name + " = " + std::to_string(v) + " is outside " +
                                          std::to_string(lo) + ".." + std::to_string(hi));
        }
        *p = v;
      }
      v1::Frame r;
      r.mutable_param_value()->set_name(name);
      r.mutable_param_value()->set_value(*p);
      return r;
    }
    case v1::Frame::kEstop: {
      // Any session may stop the robot, lease or not. The reply waits for sai-rt's state to show
      // the latch on every arm (on_rt_frame), or becomes an Error after estop_ack_timeout_ms.
      v1::Frame e;
      e.mutable_estop();
      to_rt.push_back(e);
      pending_estops_.push_back({id, now_ns});
      return v1::Frame{};  // deferred
    }
    case v1::Frame::kCancelGoal: {
      if (auto e = need_lease()) return *e;
      if (!f.cancel_goal().arm().empty()) {
        int idx = -1;
        if (auto e = check_arm(f.cancel_goal().arm(), idx)) return *e;
      }
      to_rt.push_back(f);
      return ok_reply(f.cancel_goal().arm().empty()
                          ? "goals cancelled on every arm"
                          : "goal cancelled on arm '" + f.cancel_goal().arm() + "'");
    }
    case v1::Frame::kTare: {
      // Zeroes the held-mass estimate that pour tasks measure against: an operator action.
      if (auto e = need_lease()) return *e;
      if (!f.tare().arm().empty()) {
        int idx = -1;
        if (auto e = check_arm(f.tare().arm(), idx)) return *e;
      }
      to_rt.push_back(f);
      return ok_reply(f.tare().arm().empty() ? "tare on every arm"
                                             : "tare on arm '" + f.tare().arm() + "'");
    }
    case v1::Frame::kReset:
    case v1::Frame::kHold: {
      if (auto e = need_lease()) return *e;
      to_rt.push_back(f);
      return ok_reply();
    }
    case v1::Frame::kSetMode: {
      if (auto e = need_lease()) return *e;
      return set_mode(c, f, to_rt);
    }
    case v1::Frame::kTeleop:
    case v1::Frame::kGoal: {
      const bool teleop = f.body_case() == v1::Frame::kTeleop;
      if (auto e = need_lease()) return *e;
      int idx = -1;
      if (auto e = check_arm(teleop ? f.teleop().arm() : f.goal().arm(), idx)) return *e;
      if (auto e = check_pose(teleop ? f.teleop().pose() : f.goal().pose(),
                              teleop ? "teleop.pose" : "goal.pose")) {
        return *e;
      }
      if (teleop) {
        if (auto e = check_rate(idx)) return *e;
        if (shared_ && shared_->active() && shared_->arm() == f.teleop().arm()) {
          // Shared mode: the sample goes to arbitration, which sends the robot's goals.
          shared_->on_teleop(f.teleop(), now_ns);
          return ok_reply();
        }
      }
      v1::Frame out = f;
      if (teleop && out.teleop().sample_stamp_ns() == 0) {
        out.mutable_teleop()->set_sample_stamp_ns(f.header().stamp_ns());
      }
      to_rt.push_back(std::move(out));
      return ok_reply();
    }
    case v1::Frame::kJog: {
      if (auto e = need_lease()) return *e;
      int idx = -1;
      if (auto e = check_arm(f.jog().arm(), idx)) return *e;
      const auto& arm = arms_[static_cast<std::size_t>(idx)];
      if (auto e = proto::check_jog(f.jog(), arm.vel_max)) return error_reply(c, *e);
      if (auto e = check_rate(idx)) return *e;
      v1::Frame out = f;
      if (out.jog().sample_stamp_ns() == 0)
        out.mutable_jog()->set_sample_stamp_ns(f.header().stamp_ns());
      to_rt.push_back(std::move(out));
      return ok_reply();
    }
    case v1::Frame::kObstacles: {
      if (auto e = need_lease()) return *e;
      const auto& os = f.obstacles();
      int idx = -1;
      if (!os.arm().empty()) {
        if (auto e = check_arm(os.arm(), idx)) return *e;
      }
      if (auto e = proto::check_obstacles(os)) return error_reply(c, *e);
      to_rt.push_back(f);
      return ok_reply();
    }
    case v1::Frame::kPourRequest:
    case v1::Frame::kPourCancel: {
      if (auto e = need_lease()) return *e;
      return dispatch_pour(c, f, now_ns);
    }
    case v1::Frame::kRecordControl:
    case v1::Frame::kReplay: {
      if (f.has_replay()) {
        if (auto e = need_lease()) return *e;
      } else if (f.record_control().action() != v1::RecordControl::STATUS &&
                 c.role != v1::ROLE_OPERATOR) {
        return err(E::NOT_PERMITTED,
                   "starting or stopping a recording is an operator action; "
                   "this session is an observer");
      }
      if (!control_) return err(E::UNSUPPORTED, "this sai-host has no recorder");
      v1::Frame r = control_(f);
      if (r.has_error()) return error_reply(c, r.error());
      return r;
    }
    default:
      return err(E::UNSUPPORTED,
                 std::string("'") + proto::body_name(f) + "' is not a request a client may send");
  }
}

v1::Frame GatewayCore::dispatch_pour(ClientRecord& c, const v1::Frame& f, std::int64_t now_ns) {
  if (!pour_) {
    return error_reply(c,
                       proto::wire_error(v1::Error::UNSUPPORTED, "this sai-host has no pour task"));
  }
  auto r = f.has_pour_request() ? pour_->on_request(f.pour_request(), now_ns)
                                : pour_->on_cancel(f.pour_cancel(), now_ns);
  if (!r) return error_reply(c, r.error());
  return ok_reply(*r);
}

void GatewayCore::on_rt_frame(const v1::Frame& f, std::int64_t now_ns) {
  rt_last_ns_ = now_ns;
  if (!f.has_robot_state()) return;
  rt_state_ = f.robot_state();
  if (pour_) pour_->on_state(*rt_state_, now_ns);
  // E-stop acknowledgement: this state arrived after the requests; does it show every arm's
  // latch?
  if (pending_estops_.empty()) return;
  bool latched = rt_state_->arms_size() == static_cast<int>(arms_.size());
  for (const auto& a : rt_state_->arms()) latched = latched && a.estop_latched();
  if (!latched) return;
  for (const auto& p : pending_estops_) {
    replies_.emplace_back(p.id, ok_reply("e-stop latched on every arm (sai-rt confirmed)"));
  }
  pending_estops_.clear();
}

void GatewayCore::tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt) {
  last_now_ns_ = now_ns;
  const auto ack_timeout = static_cast<std::int64_t>(config_.estop_ack_timeout_ms * 1e6);
  for (auto it = pending_estops_.begin(); it != pending_estops_.end();) {
    if (now_ns - it->sent_ns <= ack_timeout) {
      ++it;
      continue;
    }
    auto c = clients_.find(it->id);
    v1::Error e = proto::wire_error(
        v1::Error::RT_UNAVAILABLE,
        "e-stop sent to sai-rt, but its state did not show the latch on every arm within " +
            std::to_string(static_cast<int>(config_.estop_ack_timeout_ms)) +
            " ms; the robot may still be moving: use the hardware e-stop and check sai-rt");
    if (c != clients_.end()) {
      replies_.emplace_back(it->id, error_reply(c->second, std::move(e)));
    } else {
      v1::Frame f;
      *f.mutable_error() = std::move(e);
      replies_.emplace_back(it->id, std::move(f));
    }
    it = pending_estops_.erase(it);
  }
  if (shared_) {
    // Shared-mode goals pass the same workspace box as operator goals.
    std::vector<v1::Frame> produced;
    shared_->tick(now_ns, produced, telemetry_);
    for (auto& f : produced) {
      const v1::Pose* p = f.has_goal()     ? &f.goal().pose()
                          : f.has_teleop() ? &f.teleop().pose()
                                           : nullptr;
      if (p != nullptr && outside_workspace(*p, "shared-mode goal")) {
        ++shared_goals_refused_;
        continue;
      }
      // A running pour owns its arm: the skill does not drive it meanwhile.
      if (p != nullptr && pour_ && pour_->active_arm() &&
          *pour_->active_arm() == (f.has_goal() ? f.goal().arm() : f.teleop().arm())) {
        continue;
      }
      to_rt.push_back(std::move(f));
    }
  }
  if (pour_) {
    // The pour task's goals pass the same workspace box as operator goals; one outside ends it.
    std::vector<v1::Frame> produced;
    pour_->tick(now_ns, produced, telemetry_);
    for (auto& f : produced) {
      if (f.has_goal()) {
        if (auto e = outside_workspace(f.goal().pose(), "pour goal")) {
          pour_->abort("goal-outside-workspace: " + *e, now_ns);
          v1::Frame cg;
          cg.mutable_cancel_goal()->set_arm(f.goal().arm());
          to_rt.push_back(std::move(cg));
          break;
        }
      }
      to_rt.push_back(std::move(f));
    }
  }
  if (lease_holder_ && now_ns > lease_deadline_ns()) {
    lease_holder_.reset();
    ++lease_expiries_;
    end_shared(&to_rt);
    cancel_all_goals(to_rt);
    v1::Frame h;
    h.mutable_hold();
    to_rt.push_back(h);
  }
}

v1::Status GatewayCore::status(std::int64_t now_ns) const {
  v1::Status s;
  s.set_robot(robot_);
  for (const auto& a : arms_) s.add_arms(a.name);
  if (lease_holder_ && now_ns <= lease_deadline_ns()) {
    auto it = clients_.find(*lease_holder_);
    s.set_lease_holder(it != clients_.end() ? it->second.name : "");
    s.set_lease_expires_in_s(static_cast<double>(lease_deadline_ns() - now_ns) * 1e-9);
  }
  if (shared_) *s.mutable_skill() = shared_->status();
  s.set_mode(mode_);
  s.set_rt_link_ok(rt_link_ok(now_ns));
  if (rt_state_) *s.mutable_state() = *rt_state_;
  for (const auto& [id, c] : clients_) {
    auto* cs = s.add_clients();
    cs->set_name(c.name);
    cs->set_role(c.role);
    cs->set_requests(c.requests);
    cs->set_errors(c.errors);
    cs->set_rate_limited(c.rate_limited);
    cs->set_lease_holder(lease_holder_ && *lease_holder_ == id && now_ns <= lease_deadline_ns());
  }
  s.set_malformed_frames(malformed_);
  return s;
}

}  // namespace sai::host
