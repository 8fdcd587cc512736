#include "host/pour/pour_service.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "shared/config/search_path.hpp"

namespace sai::host::pour {

namespace {

constexpr double kStatusHz = 10.0;
constexpr double kFinalRepeatS = 2.0;
constexpr const char* kControllers = "policy, pd, open_loop, regulator, flow";

using E = v1::Error;

std::unexpected<v1::Error> fail(E::Code code, const std::string& msg) {
  return std::unexpected(proto::wire_error(code, msg));
}

bool plain_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

std::string known_names(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

ArmSafety safety_of(v1::SafetyState s) {
  switch (s) {
    case v1::SAFETY_READY:
      return ArmSafety::kReady;
    case v1::SAFETY_ENABLED:
      return ArmSafety::kEnabled;
    case v1::SAFETY_HOLD:
      return ArmSafety::kHold;
    case v1::SAFETY_FAULT:
      return ArmSafety::kFault;
    default:
      return ArmSafety::kDisabled;
  }
}

std::uint32_t fnv1a(const std::string& s) {
  std::uint32_t h = 2166136261u;
  for (unsigned char c : s) h = (h ^ c) * 16777619u;
  return h;
}

void set_pose(v1::Pose* p, const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.linear());
  p->mutable_position()->set_x(t.translation().x());
  p->mutable_position()->set_y(t.translation().y());
  p->mutable_position()->set_z(t.translation().z());
  p->mutable_orientation()->set_w(q.w());
  p->mutable_orientation()->set_x(q.x());
  p->mutable_orientation()->set_y(q.y());
  p->mutable_orientation()->set_z(q.z());
}

}  // namespace

PourService::PourService(const robot::RobotModel& model, PourServiceOptions options)
    : model_(model), options_(std::move(options)) {}

Result<std::unique_ptr<PourService>> PourService::create(const robot::RobotModel& model) {
  PourServiceOptions o;
  if (auto f = config::find_config_file("host/pour.yaml")) {
    auto s = load_pour_settings(*f);
    if (!s) return std::unexpected(s.error());
    o.settings = *s;
  }
  return std::make_unique<PourService>(model, std::move(o));
}

Result<std::filesystem::path> PourService::find(const std::string& kind,
                                                const std::string& name) const {
  if (!options_.config_dir.empty()) {
    const auto p = options_.config_dir / kind / (name + ".yaml");
    if (std::filesystem::exists(p)) return p;
    return make_error(ErrorCode::kNotFound,
                      "unknown " + kind.substr(0, kind.size() - 1) + " '" + name +
                          "'; known: " + known_names(options_.config_dir / kind));
  }
  auto root = config::find_config_root(kind);
  if (!root) return std::unexpected(root.error());
  const auto p = *root / kind / (name + ".yaml");
  if (std::filesystem::exists(p)) return p;
  return make_error(ErrorCode::kNotFound, "unknown " + kind.substr(0, kind.size() - 1) + " '" +
                                              name + "'; known: " + known_names(*root / kind));
}

std::optional<std::string> PourService::active_arm() const {
  if (!active()) return std::nullopt;
  return task_->spec().arm;
}

std::expected<std::string, v1::Error> PourService::on_request(const v1::PourRequest& r,
                                                              std::int64_t now_ns) {
  const PourSettings& st = options_.settings;
  // Arm: the one with the wrist F/T sensor.
  if (!model_.ft_sensor) {
    return fail(E::UNSUPPORTED, "pour_request: robot '" + model_.name +
                                    "' has no wrist F/T sensor (ft_sensor: in its YAML) to weigh "
                                    "the pour");
  }
  const std::string& ft_arm = model_.arms[static_cast<std::size_t>(model_.ft_sensor->arm)].name;
  const std::string arm = r.arm().empty() ? ft_arm : r.arm();
  int idx = -1;
  for (std::size_t i = 0; i < model_.arms.size(); ++i) {
    if (model_.arms[i].name == arm) idx = static_cast<int>(i);
  }
  if (idx < 0) {
    std::string known;
    for (const auto& a : model_.arms) known += (known.empty() ? "" : ", ") + a.name;
    return fail(E::UNKNOWN_ARM,
                "pour_request.arm: unknown arm '" + arm + "'; " + model_.name + " has: " + known);
  }
  if (idx != model_.ft_sensor->arm) {
    return fail(E::UNSUPPORTED, "pour_request.arm: arm '" + arm +
                                    "' has no wrist F/T sensor; pour with arm '" + ft_arm + "'");
  }
  if (!std::isfinite(r.target_g())) {
    return fail(E::NOT_FINITE, "pour_request.target_g is not finite");
  }
  if (!(r.target_g() > 0.0 && r.target_g() <= st.max_target_g)) {
    char b[160];
    std::snprintf(b, sizeof b, "pour_request.target_g = %g g is outside (0, %g] g", r.target_g(),
                  st.max_target_g);
    return fail(E::OUT_OF_RANGE, b);
  }
  if (!plain_name(r.liquid())) {
    return fail(E::UNKNOWN_NAME, "pour_request.liquid: '" + r.liquid() +
                                     "' is not a liquid name (config/liquids/NAME.yaml)");
  }
  const std::string container = r.container().empty() ? "cup" : r.container();
  if (!plain_name(container)) {
    return fail(E::UNKNOWN_NAME, "pour_request.container: '" + container +
                                     "' is not a container name (config/containers/NAME.yaml)");
  }
  const std::string controller = r.controller().empty() ? "pd" : r.controller();
  if (controller != "policy" && controller != "pd" && controller != "open_loop" &&
      controller != "regulator" && controller != "flow") {
    return fail(E::UNKNOWN_NAME, "pour_request.controller: unknown controller '" + controller +
                                     "'; known: " + kControllers);
  }
  if (!r.policy().empty() && controller != "policy") {
    return fail(E::OUT_OF_RANGE,
                "pour_request.policy is for controller 'policy', not '" + controller + "'");
  }
  std::optional<Eigen::Vector3d> receiver;
  if (r.has_receiver()) {
    const auto& p = r.receiver().position();
    receiver = Eigen::Vector3d(p.x(), p.y(), p.z());
    if (!receiver->allFinite()) return fail(E::NOT_FINITE, "pour_request.receiver is not finite");
    const Eigen::Vector3d base =
        model_.arms[static_cast<std::size_t>(idx)].chain.base().translation();
    if ((*receiver - base).norm() > 1.5) {
      return fail(E::OUT_OF_RANGE, "pour_request.receiver.position is " +
                                       std::to_string((*receiver - base).norm()) +
                                       " m from the arm's base (at most 1.5 m)");
    }
  }
  if (active()) {
    return fail(E::BUSY, "a pour already runs on arm '" + task_->spec().arm + "' (phase " +
                             to_string(task_->phase()) + "); cancel it first (saictl pour-cancel)");
  }
  // The arm must be ready to move: a state, no e-stop, no fault, no stopping hold.
  if (!arm_state_ || now_ns - arm_state_ns_ > static_cast<std::int64_t>(st.state_timeout_s * 1e9)) {
    return fail(E::RT_UNAVAILABLE, "pour_request: no recent state of arm '" + arm +
                                       "' from sai-rt; is sai-rt running and linked?");
  }
  const v1::ArmState& a = *arm_state_;
  if (a.estop_latched() || a.state() == v1::SAFETY_FAULT || a.state() == v1::SAFETY_DISABLED ||
      (a.state() == v1::SAFETY_HOLD && a.reason() != "stale-command" &&
       a.reason() != "planner-failure")) {
    return fail(E::RT_UNAVAILABLE, "pour_request: arm '" + arm + "' is " +
                                       (a.estop_latched() ? std::string("e-stopped")
                                                          : v1::SafetyState_Name(a.state())) +
                                       (a.reason().empty() ? "" : " (" + a.reason() + ")") +
                                       "; reset it first (saictl reset)");
  }
  if (!a.ft_valid()) {
    return fail(E::RT_UNAVAILABLE,
                "pour_request: arm '" + arm + "' reports no valid wrist F/T reading to weigh with");
  }
  // Configs.
  PourSpec spec;
  spec.arm = arm;
  auto lf = find("liquids", r.liquid());
  if (!lf) return fail(E::UNKNOWN_NAME, "pour_request.liquid: " + lf.error().message);
  auto liquid = load_liquid_features(*lf);
  if (!liquid) return fail(E::UNKNOWN_NAME, "pour_request.liquid: " + liquid.error().message);
  spec.liquid = *liquid;
  auto cf = find("containers", container);
  if (!cf) return fail(E::UNKNOWN_NAME, "pour_request.container: " + cf.error().message);
  auto cg = load_container_geometry(*cf);
  if (!cg) return fail(E::UNKNOWN_NAME, "pour_request.container: " + cg.error().message);
  spec.container = *cg;
  auto rf = find("containers", st.receiver_container);
  if (!rf) return fail(E::UNKNOWN_NAME, "pour.yaml receiver_container: " + rf.error().message);
  auto rg = load_container_geometry(*rf);
  if (!rg) return fail(E::UNKNOWN_NAME, "pour.yaml receiver_container: " + rg.error().message);
  spec.receiver = *rg;
  spec.receiver_position = receiver;
  spec.target_g = r.target_g();
  spec.controller = controller;
  spec.arm_model = &model_.arms[static_cast<std::size_t>(idx)];
  BaselineParams bp;
  bp.max_rotation_speed = st.max_rotation_speed;
  bp.stop_threshold_g = st.tolerance_g;
  bp.pd_kp = st.pd_kp;
  bp.pd_kd = st.pd_kd;
  // Open loop needs the initial fill: the held mass now less the empty container.
  const double fill_g = a.held_mass_g() - 1000.0 * spec.container.mass_kg;
  bp.fill_ml = std::max(1.0, fill_g / (spec.liquid.density / 1000.0));
  std::optional<PolicyFile> policy;
  if (controller == "policy") {
    std::filesystem::path file = r.policy();
    if (file.empty()) {
      if (!options_.config_dir.empty()) {
        file = options_.config_dir / "policies" / "pournet.policy";
      } else {
        auto f = config::find_config_file("policies/pournet.policy");
        if (!f) return fail(E::UNKNOWN_NAME, "pour_request.policy: " + f.error().message);
        file = *f;
      }
    }
    auto pf = PolicyFile::load(file);
    if (!pf) return fail(E::UNKNOWN_NAME, "pour_request.policy: " + pf.error().message);
    policy = std::move(*pf);
    char id[32];
    std::snprintf(id, sizeof id, "@%08x", fnv1a(policy->serialize()));
    spec.policy_id = file.filename().string() + id;
  }
  auto ctl = make_controller(controller, bp, policy ? &*policy : nullptr);
  if (!ctl) return fail(E::UNKNOWN_NAME, "pour_request.controller: " + ctl.error().message);
  double avg = 0.0;
  for (double e : errors_) avg += e;
  if (!errors_.empty()) avg /= static_cast<double>(errors_.size());
  task_ = std::make_unique<PourTask>(std::move(spec), std::move(*ctl), st, now_ns, avg);
  ++pour_id_;
  last_phase_.clear();
  next_status_ns_ = now_ns;
  final_until_ns_ = 0;
  char b[200];
  std::snprintf(b, sizeof b, "pour %llu: %g g of %s on arm '%s' with %s",
                static_cast<unsigned long long>(pour_id_), r.target_g(), r.liquid().c_str(),
                arm.c_str(), controller.c_str());
  return std::string(b);
}

std::expected<std::string, v1::Error> PourService::on_cancel(const v1::PourCancel& c,
                                                             std::int64_t now_ns) {
  if (!active()) return fail(E::OUT_OF_RANGE, "pour_cancel: no pour is running");
  if (!c.arm().empty() && c.arm() != task_->spec().arm) {
    return fail(E::UNKNOWN_ARM, "pour_cancel.arm: no pour runs on arm '" + c.arm() +
                                    "' (it runs on '" + task_->spec().arm + "')");
  }
  task_->cancel(now_ns);
  return std::string("pour cancelled: tilting back, then holding");
}

void PourService::on_state(const v1::RobotState& rs, std::int64_t now_ns) {
  const std::string arm =
      active()
          ? task_->spec().arm
          : (model_.ft_sensor ? model_.arms[static_cast<std::size_t>(model_.ft_sensor->arm)].name
                              : std::string());
  for (const auto& a : rs.arms()) {
    if (a.arm() != arm) continue;
    arm_state_ = a;
    arm_state_ns_ = now_ns;
    if (!active()) return;
    ArmSnapshot s;
    s.received_ns = now_ns;
    s.cycle = a.cycle();
    const auto& p = a.ee_pose();
    s.ee = Eigen::Isometry3d::Identity();
    s.ee.linear() = Eigen::Quaterniond(p.orientation().w(), p.orientation().x(),
                                       p.orientation().y(), p.orientation().z())
                        .normalized()
                        .toRotationMatrix();
    s.ee.translation() = Eigen::Vector3d(p.position().x(), p.position().y(), p.position().z());
    for (const auto& m : model_.arms) {
      if (m.name == arm) s.base = m.chain.base().translation();
    }
    s.joints.assign(a.position().begin(), a.position().end());
    s.held_mass_g = a.held_mass_g();
    s.stamp_ns = static_cast<std::int64_t>(a.servo_stamp_ns());
    s.weight_valid = a.ft_valid();
    s.safety = safety_of(a.state());
    s.reason = a.reason();
    s.estop = a.estop_latched();
    s.plan_failure = a.plan_failure();
    if (a.has_twin_poured_g()) s.twin_poured_g = a.twin_poured_g();
    if (a.has_twin_spilled_g()) s.twin_spilled_g = a.twin_spilled_g();
    task_->on_state(s);
    return;
  }
}

void PourService::abort(const std::string& reason, std::int64_t now_ns) {
  if (active()) task_->abort(reason, now_ns);
}

v1::PourStatus PourService::make_status(std::int64_t now_ns) const {
  v1::PourStatus s;
  const PourProgress p = task_->progress(now_ns);
  s.set_pour_id(pour_id_);
  s.set_arm(task_->spec().arm);
  s.set_phase(to_string(p.phase));
  s.set_active(p.active);
  s.set_measured_g(p.measured_g);
  s.set_target_g(p.target_g);
  s.set_error_g(p.error_g);
  s.set_tilt_rad(p.tilt_rad);
  s.set_controller(task_->spec().controller);
  s.set_policy_id(task_->spec().policy_id);
  s.set_liquid(task_->spec().liquid.name);
  s.set_elapsed_s(p.elapsed_s);
  s.set_reason(p.reason);
  if (p.spilled_g) s.set_spilled_g(*p.spilled_g);
  if (p.poured_truth_g) s.set_poured_truth_g(*p.poured_truth_g);
  s.set_pour_s(p.pour_s);
  return s;
}

void PourService::tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt,
                       std::vector<v1::Frame>& telemetry) {
  if (!task_) return;
  const bool was_active = task_->active();
  if (was_active) {
    const TaskOutput out = task_->tick(now_ns);
    const std::string& arm = task_->spec().arm;
    if (out.obstacle) {
      v1::Frame f;
      auto* os = f.mutable_obstacles();
      os->set_arm(arm);
      auto* o = os->add_obstacles();
      o->set_id(160);
      o->set_shape(v1::Obstacle::CYLINDER);
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.translation() = out.obstacle->centre;
      set_pose(o->mutable_pose(), t);
      o->mutable_size()->set_x(out.obstacle->radius);
      o->mutable_size()->set_y(out.obstacle->length);
      to_rt.push_back(std::move(f));
    }
    if (out.goal) {
      v1::Frame f;
      f.mutable_goal()->set_arm(arm);
      set_pose(f.mutable_goal()->mutable_pose(), *out.goal);
      to_rt.push_back(std::move(f));
    }
    if (out.cancel_goal) {
      v1::Frame f;
      f.mutable_cancel_goal()->set_arm(arm);
      to_rt.push_back(std::move(f));
    }
  }
  const bool ended = was_active && !task_->active();
  if (ended) {
    final_until_ns_ = now_ns + static_cast<std::int64_t>(kFinalRepeatS * 1e9);
    if (task_->phase() == PourPhase::kDone) {
      const double e = std::abs(task_->progress(now_ns).error_g);
      if (e <= 10.0) {
        errors_.push_back(e);
        while (errors_.size() > 10) errors_.pop_front();
      }
    }
  }
  const std::string phase = to_string(task_->phase());
  const bool publish = phase != last_phase_ || (task_->active() && now_ns >= next_status_ns_) ||
                       (!task_->active() && now_ns <= final_until_ns_ && now_ns >= next_status_ns_);
  if (!publish) return;
  last_phase_ = phase;
  next_status_ns_ = now_ns + static_cast<std::int64_t>(1e9 / kStatusHz);
  v1::Frame f;
  *f.mutable_pour_status() = make_status(now_ns);
  last_ = f.pour_status();
  telemetry.push_back(std::move(f));
}

}  // namespace sai::host::pour
