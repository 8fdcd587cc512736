#include "host/gateway/shared_mode.hpp"

#include <algorithm>
#include <cmath>

#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm_io.hpp"
#include "host/skill/skill_config.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::host {

Eigen::VectorXd SkillFrame::to_skill(const Eigen::Vector3d& world) const {
  return axes.transpose() * (world - origin) / scale;
}

Eigen::Vector3d SkillFrame::to_world(const Eigen::VectorXd& s,
                                     const Eigen::Vector3d& reference) const {
  Eigen::Vector3d off = reference - origin;
  off -= axes * (axes.transpose() * off);
  return origin + off + scale * (axes * s);
}

Result<SkillFrame> make_skill_frame(const std::string& plane, const Eigen::Vector3d& origin,
                                    double scale, int dim) {
  if (!origin.allFinite() || !(scale > 0.0) || !(scale <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill frame: the origin must be finite and the scale in (0, 1] m per unit");
  }
  bool valid = plane.size() == 2 || plane.size() == 3;
  for (std::size_t i = 0; i < plane.size(); ++i) {
    valid = valid && plane[i] >= 'x' && plane[i] <= 'z' &&
            plane.find(plane[i], i + 1) == std::string::npos;
  }
  if (!valid) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill frame: plane '" + plane +
                          "' must name 2 or 3 distinct world axes "
                          "(xy, xz, yz, yx, zx, zy; xyz for 3D skills)");
  }
  if (static_cast<int>(plane.size()) != dim) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skill frame: plane '" + plane + "' has " + std::to_string(plane.size()) +
                          " axes but the skill models are " + std::to_string(dim) + "-D; use " +
                          (dim == 3 ? "xyz" : "two axes such as yz"));
  }
  SkillFrame f;
  f.origin = origin;
  f.scale = scale;
  f.plane = plane;
  f.axes = Eigen::MatrixXd::Zero(3, dim);
  for (int i = 0; i < dim; ++i) f.axes(plane[static_cast<std::size_t>(i)] - 'x', i) = 1.0;
  return f;
}

Result<std::unique_ptr<SharedMode>> SharedMode::create(const SharedModeOptions& options) {
  auto cfg = skill::load_skill_config(
      options.skill_config.empty() ? skill::default_skill_config_path() : options.skill_config);
  if (!cfg) return std::unexpected(cfg.error());
  auto files = skill::list_files(options.models_dir, ".hsmm.yaml");
  if (!files) return std::unexpected(files.error());
  if (files->empty()) {
    return make_error(ErrorCode::kNotFound,
                      "shared mode: no *.hsmm.yaml skill models in " + options.models_dir.string() +
                          "; train them with `sai-host skills train --demos DIR --out " +
                          options.models_dir.string() + "`");
  }
  std::vector<skill::HsmmModel> models;
  for (const auto& f : *files) {
    auto m = skill::load_hsmm(f);
    if (!m) return std::unexpected(m.error());
    models.push_back(std::move(*m));
  }
  for (const auto& m : models) {
    if (m.position_dim != models.front().position_dim ||
        std::abs(m.dt - models.front().dt) > 1e-12) {
      return make_error(ErrorCode::kInvalidArgument, "shared mode: skill '" + m.name +
                                                         "' has another dimension or sample period "
                                                         "than '" +
                                                         models.front().name + "'; all models of " +
                                                         options.models_dir.string() +
                                                         " must match");
    }
  }
  if (!(options.config.max_autonomy_s > 0.0) || !(options.config.status_hz > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "shared mode: max_autonomy_s and status_hz must be > 0");
  }
  const double dt = models.front().dt;
  const auto& p = cfg->params;
  auto arb = skill::Arbitrator::create(std::move(models), p, options.policy);
  if (!arb) return std::unexpected(arb.error());
  return std::unique_ptr<SharedMode>(
      new SharedMode(options, std::move(*arb), dt, p.update_period_s, p.resample_step,
                     static_cast<std::int64_t>(std::llround(p.deadline_s * 1e9))));
}

SharedMode::SharedMode(SharedModeOptions options, skill::Arbitrator arb, double sample_period_s,
                       double update_period_s, double resample_step, std::int64_t deadline_ns)
    : options_(std::move(options)),
      arb_(std::move(arb)),
      link_(deadline_ns),
      sample_period_ns_(static_cast<std::int64_t>(std::llround(sample_period_s * 1e9))),
      update_period_ns_(static_cast<std::int64_t>(std::llround(update_period_s * 1e9))),
      resample_step_(resample_step) {
  recent_.reserve(kSpeedWindow);
}

std::int64_t SharedMode::tick_period_ns() const {
  if (arb_.mode() == skill::ArbitrationMode::kDirect) return sample_period_ns_;
  if (!(operator_speed_ > 0.0)) return update_period_ns_;
  const double period = resample_step_ / operator_speed_ * 1e9;
  return std::clamp(static_cast<std::int64_t>(period), sample_period_ns_, update_period_ns_);
}

void SharedMode::begin(const std::string& arm, SkillFrame frame) {
  arm_ = arm;
  frame_ = std::move(frame);
  arb_.reset();
  link_.reset();
  active_ = true;
  have_sample_ = false;
  next_tick_ns_ = 0;
  next_status_ns_ = 0;
  last_mode_ = skill::ArbitrationMode::kDirect;
  dropouts_ = reconnections_ = 0;
  recent_.clear();
  recent_next_ = 0;
  operator_speed_ = 0.0;
  switch_latency_us_ = 0.0;
  alpha_ = 1.0;
  last_error_.clear();
  last_goal_.resize(0);
  in_switch_ = false;
  switch_step_max_ = 0.0;
}

void SharedMode::end() {
  active_ = false;
  arb_.reset();
  link_.reset();
}

bool SharedMode::autonomy_active() const {
  const auto m = arb_.mode();
  return active_ && (m == skill::ArbitrationMode::kToSkill || m == skill::ArbitrationMode::kSkill);
}

void SharedMode::on_teleop(const v1::TeleopSample& s, std::int64_t now_ns) {
  if (!active_) return;
  if (link_.on_sample(now_ns) == netmon::LinkEvent::kReconnected) {
    ++reconnections_;
    arb_.on_reconnect(now_ns);
    recent_.clear();  // the speed window must not span the gap
    recent_next_ = 0;
  }
  const auto& p = s.pose().position();
  last_world_ = Eigen::Vector3d(p.x(), p.y(), p.z());
  orientation_ = s.pose().orientation();
  // Take the operator's samples at the models' sample period (by its own stamps; arrival time
  // when it sends none). After a gap the grid restarts at the sample.
  const auto stamp =
      s.sample_stamp_ns() != 0 ? static_cast<std::int64_t>(s.sample_stamp_ns()) : now_ns;
  if (have_sample_ && stamp < next_sample_stamp_ - sample_period_ns_ / 2) return;
  if (!have_sample_ || stamp > next_sample_stamp_ + 2 * sample_period_ns_) {
    next_sample_stamp_ = stamp + sample_period_ns_;
  } else {
    next_sample_stamp_ += sample_period_ns_;
  }
  have_sample_ = true;
  const Eigen::VectorXd p_skill = frame_.to_skill(last_world_);
  auto r = arb_.push_sample(now_ns, p_skill);
  if (!r) {
    last_error_ = r.error().message;
    return;
  }
  // Operator speed: path length over the last kSpeedWindow samples / their time span.
  if (recent_.size() < kSpeedWindow) {
    recent_.emplace_back(p_skill, stamp);
  } else {
    recent_[recent_next_] = {p_skill, stamp};
  }
  recent_next_ = (recent_next_ + 1) % kSpeedWindow;
  if (recent_.size() >= 2) {
    const std::size_t n = recent_.size();
    const std::size_t oldest = n < kSpeedWindow ? 0 : recent_next_;
    double len = 0.0;
    for (std::size_t k = 1; k < n; ++k) {
      len += (recent_[(oldest + k) % n].first - recent_[(oldest + k - 1) % n].first).norm();
    }
    const double span =
        static_cast<double>(recent_[(oldest + n - 1) % n].second - recent_[oldest].second) * 1e-9;
    if (span > 0.0 && !link_.in_dropout() && arb_.mode() == skill::ArbitrationMode::kDirect) {
      operator_speed_ = len / span;
    }
  }
  if (next_tick_ns_ == 0) next_tick_ns_ = now_ns;
}

void SharedMode::emit(std::int64_t now_ns, std::vector<v1::Frame>& to_rt) {
  const skill::Goal g = arb_.tick(now_ns);
  if (!g.valid) return;
  alpha_ = g.alpha;
  if (in_switch_ && last_goal_.size() == g.position.size()) {
    switch_step_max_ = std::max(switch_step_max_, (g.position - last_goal_).norm());
  }
  if (g.mode == skill::ArbitrationMode::kDirect) in_switch_ = false;
  last_goal_ = g.position;
  const Eigen::Vector3d w = frame_.to_world(g.position, last_world_);
  if (!w.allFinite()) {
    last_error_ = "a non-finite goal was computed and dropped (the robot keeps its last goal)";
    return;
  }
  v1::Frame f;
  auto* t = f.mutable_teleop();
  t->set_arm(arm_);
  auto* pose = t->mutable_pose();
  pose->mutable_position()->set_x(w.x());
  pose->mutable_position()->set_y(w.y());
  pose->mutable_position()->set_z(w.z());
  *pose->mutable_orientation() = orientation_;
  t->set_sample_seq(++goal_seq_);
  t->set_sample_stamp_ns(static_cast<std::uint64_t>(now_ns));
  to_rt.push_back(std::move(f));
}

void SharedMode::tick(std::int64_t now_ns, std::vector<v1::Frame>& to_rt,
                      std::vector<v1::Frame>& to_ops) {
  if (!active_) return;
  if (link_.poll(now_ns) == netmon::LinkEvent::kDropout) {
    // Deadline fired: switch now, not at the next period.
    const std::int64_t t0 = realtime::monotonic_ns();
    ++dropouts_;
    in_switch_ = true;
    switch_step_max_ = 0.0;
    arb_.on_dropout(now_ns);
    const std::size_t before = to_rt.size();
    emit(now_ns, to_rt);
    if (to_rt.size() > before) {
      switch_latency_us_ = static_cast<double>(realtime::monotonic_ns() - t0) * 1e-3;
    }
    next_tick_ns_ = now_ns + tick_period_ns();
  } else if (next_tick_ns_ != 0 && now_ns >= next_tick_ns_) {
    emit(now_ns, to_rt);
    next_tick_ns_ += tick_period_ns();
    if (next_tick_ns_ <= now_ns) next_tick_ns_ = now_ns + tick_period_ns();
  }
  const bool changed = arb_.mode() != last_mode_;
  last_mode_ = arb_.mode();
  if (changed || now_ns >= next_status_ns_) {
    next_status_ns_ = now_ns + static_cast<std::int64_t>(1e9 / options_.config.status_hz);
    v1::Frame f;
    *f.mutable_skill_status() = status();
    to_ops.push_back(std::move(f));
  }
}

v1::SkillStatus SharedMode::status() const {
  v1::SkillStatus s;
  const auto& st = arb_.status();
  s.set_arm(arm_);
  s.set_mode(active_ ? std::string(skill::to_string(arb_.mode())) : "off");
  s.set_policy(std::string(skill::to_string(options_.policy)));
  // The recognised skill: live in direct mode, the one arbitration switched to otherwise.
  const int live = arb_.recognizer().recognised();
  if (arb_.mode() == skill::ArbitrationMode::kDirect && live >= 0) {
    s.set_skill(arb_.recognizer().name(live));
    s.set_posterior(arb_.recognizer().posterior(live));
  } else {
    s.set_skill(st.skill_name);
    s.set_posterior(st.posterior);
  }
  s.set_registration_error(st.registration_error);
  s.set_non_rigid(st.non_rigid);
  s.set_switch_displacement(st.switch_displacement);
  s.set_alpha(alpha_);
  s.set_dropouts(dropouts_);
  s.set_reconnections(reconnections_);
  s.set_switch_latency_us(switch_latency_us_);
  const auto ia = link_.stats();
  s.set_inter_arrival_mean_ms(ia.mean_ms);
  s.set_inter_arrival_max_ms(ia.max_ms);
  s.set_link_ok(link_.connected());
  s.set_goals_sent(goal_seq_);
  s.set_rejected_samples(static_cast<std::uint64_t>(st.rejected_samples));
  s.set_last_error(!last_error_.empty() ? last_error_ : st.last_error);
  s.set_switch_step_max(switch_step_max_);
  return s;
}

}  // namespace sai::host
