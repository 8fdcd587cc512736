// GatewayCore: sai-host's request logic without sockets (issue 4 §3), so it can be tested
// frame by frame. Every request gets exactly one reply frame. It keeps the sessions (hello:
// client name, role), the control lease (one operator per robot; expires when its holder is
// silent for lease_timeout_s), per-client token-bucket rate limits and error counters, and
// validates everything (size cap, parse, version, finite, known arm, workspace box, joint
// velocity limits, sample rate, obstacle shapes) before a command is queued for sai-rt. A bad
// request is an Error reply and a counter; nothing throws.
// Motion authority (docs/safety.md): every lease change (a new holder, release, expiry) sends
// sai-rt a CancelGoal for every arm (release and expiry also a Hold), shared-mode goals pass the
// same workspace box as operator goals, and an Estop is answered only once sai-rt's state shows
// every arm's estop_latched (deferred reply, drain_replies) or with an Error after
// estop_ack_timeout_ms.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "host/gateway/gateway_config.hpp"
#include "host/gateway/shared_mode.hpp"
#include "host/pour/pour_service.hpp"
#include "proto/codec.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host {

// Who is behind a request, as established by the transport: the ZAP User-Id (the client's
// CURVE public key, Z85) and the highest role that key may take (its allowlist folder:
// KEYS/clients/operators/ -> operator, KEYS/clients/observers/ -> observer). Without
// authentication (--insecure) there is no User-Id and every client may operate.
struct PeerCredentials {
  std::string user_id;
  v1::Role max_role = v1::ROLE_OPERATOR;
};

struct ClientRecord {
  std::string name;  // from hello; empty before it
  v1::Role role = v1::ROLE_UNSPECIFIED;
  PeerCredentials peer;  // bound when the session is created; a request with another is refused
  bool hello = false;
  std::uint64_t requests = 0;
  std::uint64_t errors = 0;
  std::uint64_t rate_limited = 0;
  std::map<int, std::uint64_t> errors_by_code;
  double tokens = 0.0;
  std::int64_t last_refill_ns = 0;
  std::int64_t last_seen_ns = 0;
  std::vector<std::int64_t> last_sample_ns;  // per arm, for teleop_max_rate_hz
  std::vector<double> sample_tokens;         // per arm
};

struct GatewayArm {
  std::string name;
  int dof = 0;
  std::vector<double> vel_max;
};

class GatewayCore {
 public:
  GatewayCore(GatewayConfig config, const robot::RobotModel& model);

  // One request from client `id` (the ROUTER routing id). Returns the reply; commands for
  // sai-rt are appended to `to_rt` (header not yet stamped). A frame with no body means the reply
  // is deferred (Estop): it comes later from drain_replies.
  // `peer`: the transport's credentials of this request. A session is bound to the User-Id it
  // was created with: a request on the same routing id with another User-Id ends the old
  // session (and its lease) and starts a new one, and hello may not claim a role above
  // peer.max_role (NOT_PERMITTED).
  v1::Frame on_request(const std::string& id, const PeerCredentials& peer, const void* data,
                       std::size_t size, std::int64_t now_ns, std::vector<v1::Frame>& to_rt);
  // Without credentials (insecure transport): any role.
  v1::Frame on_request(const std::string& id, const void* data, std::size_t size,
                       std::int64_t now_ns, std::vector<v1::Frame>& to_rt) {
    return on_request(id, PeerCredentials{}, data, size, now_ns, to_rt);
  }
  // State and statistics from sai-rt.
  void on_rt_frame(const v1::Frame& f, std::int64_t now_ns);
  // Periodic work: lease expiry (-> Hold to sai-rt), session clean-up, shared-mode arbitration.
  void tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt);
  // Frames for operators (SkillStatus in shared mode) produced since the last call.
  void drain_telemetry(std::vector<v1::Frame>& to_ops);
  // Deferred replies that are due: (client id, reply).
  void drain_replies(std::vector<std::pair<std::string, v1::Frame>>& out);
  std::size_t pending_estops() const { return pending_estops_.size(); }
  std::uint64_t shared_goals_refused() const { return shared_goals_refused_; }
  // Makes MODE_SHARED available (sai-host --skills DIR).
  void enable_shared(std::unique_ptr<SharedMode> shared) { shared_ = std::move(shared); }
  const SharedMode* shared() const { return shared_.get(); }
  // Makes PourRequest / PourCancel available (issue 16 §3; Gateway::create does it).
  void enable_pour(std::unique_ptr<pour::PourService> p) { pour_ = std::move(p); }
  const pour::PourService* pour() const { return pour_.get(); }
  // RecordControl and Replay requests go to this handler once the session and role checks
  // passed (START / STOP: operator role; STATUS: any session; Replay: the lease). The Gateway
  // sets it; without one they are UNSUPPORTED. An Error reply is counted as any other.
  using ControlHandler = std::function<v1::Frame(const v1::Frame&)>;
  void set_control_handler(ControlHandler h) { control_ = std::move(h); }

  v1::Status status(std::int64_t now_ns) const;
  const ClientRecord* client(const std::string& id) const;
  std::optional<std::string> lease_holder() const { return lease_holder_; }
  std::uint64_t malformed() const { return malformed_; }
  std::uint64_t lease_expiries() const { return lease_expiries_; }
  bool rt_link_ok(std::int64_t now_ns) const;
  const GatewayConfig& config() const { return config_; }

 private:
  v1::Frame error_reply(ClientRecord& c, v1::Error e);
  v1::Frame dispatch(const std::string& id, ClientRecord& c, const v1::Frame& f,
                     std::int64_t now_ns, std::vector<v1::Frame>& to_rt);
  int arm_index(const std::string& name) const;
  bool holds_lease(const std::string& id, std::int64_t now_ns) const;
  // The lease expiry, extended by max_autonomy_s while a skill drives the shared arm.
  std::int64_t lease_deadline_ns() const;
  void end_shared(std::vector<v1::Frame>* to_rt);
  // Lease changed hands (or ended): no goal of the previous holder survives.
  void cancel_all_goals(std::vector<v1::Frame>& to_rt);
  std::optional<std::string> outside_workspace(const v1::Pose& p, const std::string& what) const;
  v1::Frame set_mode(ClientRecord& c, const v1::Frame& f, std::vector<v1::Frame>& to_rt);

  GatewayConfig config_;
  std::string robot_;
  WorkspaceBox workspace_;
  std::vector<GatewayArm> arms_;
  std::map<std::string, ClientRecord> clients_;
  std::optional<std::string> lease_holder_;  // client id
  std::int64_t lease_expires_ns_ = 0;
  std::uint64_t malformed_ = 0;
  std::uint64_t lease_expiries_ = 0;
  v1::Mode mode_ = v1::MODE_DIRECT;
  std::optional<v1::RobotState> rt_state_;
  std::int64_t rt_last_ns_ = 0;
  std::uint64_t session_counter_ = 0;
  std::unique_ptr<SharedMode> shared_;
  std::vector<v1::Frame> telemetry_;
  struct PendingEstop {
    std::string id;
    std::int64_t sent_ns = 0;
  };
  std::vector<PendingEstop> pending_estops_;
  std::vector<std::pair<std::string, v1::Frame>> replies_;
  std::uint64_t shared_goals_refused_ = 0;
  ControlHandler control_;
  // The pour task: dispatch_pour (requests), on_rt_frame (state), tick (goals, PourStatus).
  v1::Frame dispatch_pour(ClientRecord& c, const v1::Frame& f, std::int64_t now_ns);
  std::unique_ptr<pour::PourService> pour_;
  std::int64_t last_now_ns_ = 0;
};

}  // namespace sai::host
