#include "host/skill/arbitration.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "host/skill/lqt.hpp"

namespace sai::host::skill {

std::string_view to_string(ArbitrationMode mode) {
  switch (mode) {
    case ArbitrationMode::kDirect:
      return "direct";
    case ArbitrationMode::kToSkill:
      return "to_skill";
    case ArbitrationMode::kSkill:
      return "skill";
    case ArbitrationMode::kTakeover:
      return "takeover";
    case ArbitrationMode::kHold:
      return "hold";
  }
  return "unknown";
}

std::string_view to_string(SharedAutonomy policy) {
  switch (policy) {
    case SharedAutonomy::kNone:
      return "none";
    case SharedAutonomy::kStandard:
      return "standard";
    case SharedAutonomy::kSkillCpd:
      return "skill_cpd";
  }
  return "unknown";
}

Result<Arbitrator> Arbitrator::create(std::vector<HsmmModel> models, const SkillCpdParams& params,
                                      SharedAutonomy policy) {
  if (!(params.resample_step > 0.0) || !(params.alpha_step > 0.0 && params.alpha_step <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "arbitration: resample_step must be > 0 and alpha_step in (0, 1]");
  }
  auto rec = SkillRecognizer::create(models, params.recognition);
  if (!rec) return std::unexpected(rec.error());
  return Arbitrator(std::move(models), std::move(*rec), params, policy);
}

Arbitrator::Arbitrator(std::vector<HsmmModel> models, SkillRecognizer rec,
                       const SkillCpdParams& params, SharedAutonomy policy)
    : models_(std::move(models)),
      recognizer_(std::move(rec)),
      params_(params),
      policy_(policy),
      resampler_(params.resample_step) {
  for (const auto& m : models_) {
    timed_limit_ = std::max(timed_limit_, static_cast<size_t>(m.expected_length()) +
                                              static_cast<size_t>(m.states()) + 1);
  }
}

void Arbitrator::reset() {
  recognizer_.reset();
  resampler_.reset();
  path_.clear();
  timed_.clear();
  timed_ok_ = true;
  has_raw_ = false;
  connected_ = true;
  gap_ = false;
  mode_ = ArbitrationMode::kDirect;
  refined_.resize(0, 0);
  from_hold_ = false;
  step_ = 0;
  cursor_ = 0;
  alpha_ = 1.0;
  last_goal_.reset();
  status_ = {};
}

Trajectory Arbitrator::operator_path() const {
  return to_trajectory(path_, models_.front().position_dim);
}

Result<void> Arbitrator::push_sample(std::int64_t, const Eigen::VectorXd& position) {
  const int d = models_.front().position_dim;
  if (position.size() != d || !position.allFinite()) {
    ++status_.rejected_samples;
    status_.last_error =
        "operator sample rejected: need " + std::to_string(d) + " finite coordinates";
    return make_error(ErrorCode::kInvalidArgument, status_.last_error + "; sample dropped");
  }
  connected_ = true;
  if (gap_) {
    // First sample after a dropout. Near the robot's goal (the skill kept up with the operator,
    // who is then less than Delta_d plus one sample step past the robot's last Delta_d point;
    // allowed: Delta_d + max(Delta_d, two sample steps at the speed before the dropout)), the
    // operator's path resumes from that goal, so its Delta_d points continue the robot's (the
    // paper's normalisation: a point is valid once it is Delta_d from the previous robot point)
    // and the hand-back keeps the operator's phase. Otherwise it restarts where the operator is
    // now and the hand-back (eq. 5.10, rate-limited) closes the gap.
    gap_ = false;
    const double step = params_.resample_step;
    const double near =
        step + std::max(step, has_raw_ ? 2.0 * (last_raw_ - prev_raw_).norm() : 0.0);
    timed_ok_ =
        false;  // samples were lost: the operator's time index no longer matches the skill's
    timed_.clear();
    const bool resume = last_goal_ && last_goal_->size() == position.size() &&
                        (position - *last_goal_).norm() <= near;
    const Eigen::VectorXd start = resume ? *last_goal_ : position;
    resampler_.start_at(start);
    path_.push_back(start);
    cursor_ = resume ? path_.size() : path_.size() - 1;  // the robot is at `start` already
    has_raw_ = false;
  }
  if (timed_ok_) {
    // No skill's reproduction is longer than the longest expected skill length (plus one sample
    // per state for rounding); beyond that the samples cannot be time-aligned, stop keeping them.
    if (timed_.size() >= timed_limit_) {
      timed_ok_ = false;
      timed_.clear();
    } else {
      timed_.push_back(position);
    }
  }
  prev_raw_ = has_raw_ ? last_raw_ : position;
  last_raw_ = position;
  has_raw_ = true;
  if (mode_ == ArbitrationMode::kDirect || mode_ == ArbitrationMode::kTakeover ||
      mode_ == ArbitrationMode::kHold) {
    auto ok = recognizer_.update(position);
    if (!ok) return ok;
    resampler_.push(position, path_);
    status_.recognised = recognizer_.recognised();
    status_.posterior = recognizer_.posterior(recognizer_.best());
    status_.skill_name = status_.recognised >= 0 ? recognizer_.name(status_.recognised) : "";
  } else {
    // Samples during Skill: the operator is back, keep their path for the takeover.
    resampler_.push(position, path_);
  }
  return {};
}

void Arbitrator::on_dropout(std::int64_t) {
  connected_ = false;
  gap_ = true;
}

void Arbitrator::on_reconnect(std::int64_t) { connected_ = true; }

Eigen::VectorXd Arbitrator::next_operator_point() {
  if (path_.empty()) return {};
  if (path_.size() - std::min(cursor_, path_.size()) > kMaxDirectLag) {
    cursor_ = path_.size() - kMaxDirectLag;
  }
  if (cursor_ >= path_.size()) return path_.back();
  return path_[cursor_++];
}

Eigen::VectorXd Arbitrator::limit_step(const Eigen::VectorXd& target) const {
  if (!last_goal_ || target.size() != last_goal_->size() || !target.allFinite()) return target;
  const Eigen::VectorXd delta = target - *last_goal_;
  const double n = delta.norm();
  const double max_step = params_.resample_step;
  if (!(n > max_step)) return target;
  return *last_goal_ + (max_step / n) * delta;
}

Goal Arbitrator::emit(std::int64_t t_ns, const Eigen::VectorXd& p, double alpha) {
  Goal g;
  g.t_ns = t_ns;
  g.mode = mode_;
  g.alpha = alpha;
  if (p.size() > 0 && p.allFinite()) {
    // Every goal outside direct teleoperation moves at most Delta_d per tick (the switch, the
    // skill, the hand-back). kNone is the paper's "no shared autonomy" baseline and jumps back.
    last_goal_ =
        (mode_ == ArbitrationMode::kDirect || policy_ == SharedAutonomy::kNone) ? p : limit_step(p);
  }
  if (last_goal_) {
    g.position = *last_goal_;
    g.valid = true;
  }
  return g;
}

void Arbitrator::switch_to_skill() {
  mode_ = ArbitrationMode::kHold;
  const int s = recognizer_.recognised();
  status_.recognised = s;
  if (s < 0 || policy_ == SharedAutonomy::kNone || path_.size() < 2 || !has_raw_) return;
  status_.skill_name = recognizer_.name(s);
  status_.posterior = recognizer_.posterior(s);
  const HsmmModel& model = models_[s];
  const int d = model.position_dim;
  const double progress = recognizer_.progress(s);
  const Eigen::VectorXd robot = last_goal_ ? *last_goal_ : path_.back();
  Result<Trajectory> skill;
  if (policy_ == SharedAutonomy::kStandard) {
    Eigen::VectorXd x0(2 * d);
    x0.head(d) = robot;
    x0.tail(d) = (last_raw_ - prev_raw_) / model.dt;
    skill = reproduce_skill(model, x0, progress, params_.lqt_control_weight);
    if (!skill) {
      status_.last_error = skill.error().message;
      return;
    }
    Trajectory r = resample_from(robot, *skill, params_.resample_step, true);
    refined_ = r.bottomRows(std::max<Eigen::Index>(r.rows() - 1, 1));
  } else {
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(2 * d);
    x0.head(d) = model.origin;  // the skill's learned start, at rest
    skill = reproduce_skill(model, x0, 0.0, params_.lqt_control_weight);
    if (!skill) {
      status_.last_error = skill.error().message;
      return;
    }
    Trajectory h = operator_path();
    if ((h.row(h.rows() - 1).transpose() - robot).norm() > 1e-9) {
      h.conservativeResize(h.rows() + 1, Eigen::NoChange);
      h.row(h.rows() - 1) = robot.transpose();
    }
    const Trajectory timed = to_trajectory(timed_, d);
    auto reg = register_skill(h, *skill, progress, params_, timed_ok_ ? &timed : nullptr);
    if (!reg) {
      status_.last_error = reg.error().message;
      return;
    }
    refined_ = reg->refined;
    // The registration T (Algorithm 3) is estimated on the skill reproduced from its start; the
    // skill's continuation is then re-synthesised by LQT from the robot's current state (mapped
    // into the skill's frame by the inverse similarity) at the HSMM progress, and mapped by T:
    // xi_c = T(LQT(T^-1 robot, progress)). It starts at the robot with the operator's velocity and
    // converges onto the registered skill, as the standard reproduction does in the skill's own
    // frame. Falls back to the closest-step continuation (eq. 5.9) if that fails.
    // An operator drawing the registered skill itself (reg->on_skill) keeps the closest-step
    // continuation: an LQT restart at the HSMM progress would re-time the skill and cut its
    // corners.
    const Eigen::MatrixXd lin = reg->rigid.linear();
    const Eigen::VectorXd& t = reg->rigid.translation;
    if (!reg->on_skill && lin.rows() == d && lin.cols() == d && t.size() == d &&
        std::abs(lin.determinant()) > 1e-9) {
      const Eigen::MatrixXd inv = lin.inverse();
      Eigen::VectorXd x0l(2 * d);
      x0l.head(d) = inv * (robot - t);
      x0l.tail(d) = inv * ((last_raw_ - prev_raw_) / model.dt);
      auto cont = reproduce_skill(model, x0l, progress, params_.lqt_control_weight);
      if (cont && cont->rows() > 0 && cont->allFinite()) {
        const Trajectory c = reg->apply(*cont);
        if (c.allFinite()) {
          const Trajectory r = resample_from(robot, c, params_.resample_step, true);
          refined_ = r.bottomRows(std::max<Eigen::Index>(r.rows() - 1, 1));
        }
      }
    }
    status_.registration_error = reg->error;
    status_.non_rigid = reg->non_rigid;
  }
  if (refined_.rows() == 0 || !refined_.allFinite()) return;
  step_ = 0;
  alpha_ = 0.0;
  status_.switch_displacement = (refined_.row(0).transpose() - robot).norm();
  mode_ = ArbitrationMode::kSkill;
}

void Arbitrator::start_takeover() {
  mode_ = ArbitrationMode::kTakeover;
  alpha_ = 0.0;
  from_hold_ = refined_.rows() == 0;
  if (refined_.rows() == 0 && last_goal_) {
    // From a hold: nothing to blend, the held goal moves to the operator at Delta_d per tick.
    refined_ = last_goal_->transpose();
    step_ = 0;
    alpha_ = 1.0;
  }
}

Goal Arbitrator::tick(std::int64_t t_ns) {
  auto skill_point = [&]() -> Eigen::VectorXd {
    if (refined_.rows() == 0) return last_goal_ ? *last_goal_ : Eigen::VectorXd();
    const int i = std::clamp<int>(step_, 0, static_cast<int>(refined_.rows()) - 1);
    return refined_.row(i).transpose();
  };
  Goal g;
  switch (mode_) {
    case ArbitrationMode::kDirect:
      if (connected_) {
        g = emit(t_ns, next_operator_point(), 1.0);
        break;
      }
      mode_ = ArbitrationMode::kToSkill;
      status_.mode = mode_;
      switch_to_skill();
      if (mode_ == ArbitrationMode::kSkill) {
        g = emit(t_ns, skill_point(), 0.0);
        ++step_;
      } else {
        g = emit(t_ns, Eigen::VectorXd(), 0.0);  // hold
      }
      break;
    case ArbitrationMode::kToSkill:  // transient inside tick(); not observable
    case ArbitrationMode::kHold:
      if (!connected_) {
        g = emit(t_ns, Eigen::VectorXd(), 0.0);
        break;
      }
      if (policy_ == SharedAutonomy::kNone || !last_goal_) {
        mode_ = ArbitrationMode::kDirect;  // the baseline jumps back to the operator
        g = emit(t_ns, next_operator_point(), 1.0);
        break;
      }
      refined_.resize(0, 0);  // hand back from the held goal, as from a skill that stopped
      start_takeover();
      g = takeover_tick(t_ns);
      break;
    case ArbitrationMode::kSkill:
      if (connected_) {
        start_takeover();
        g = takeover_tick(t_ns);
      } else {
        g = emit(t_ns, skill_point(), 0.0);
        ++step_;
      }
      break;
    case ArbitrationMode::kTakeover:
      if (!connected_ && from_hold_) {
        // Dropped again while handing back from a hold: nothing to go back to (refined() is the
        // old held point), so switch as from Direct; the skill may be recognised by now.
        switch_to_skill();
        if (mode_ == ArbitrationMode::kSkill) {
          g = emit(t_ns, skill_point(), 0.0);
          ++step_;
        } else {
          g = emit(t_ns, Eigen::VectorXd(), 0.0);  // hold where the goal is now
        }
        break;
      }
      if (!connected_) {  // dropped again during the takeover: back to the skill (rate-limited)
        mode_ = ArbitrationMode::kSkill;
        g = emit(t_ns, skill_point(), 0.0);
        ++step_;
        break;
      }
      g = takeover_tick(t_ns);
      break;
  }
  status_.mode = mode_;
  return g;
}

Goal Arbitrator::takeover_tick(std::int64_t t_ns) {
  // Eq. 5.1 / 5.10: blend b = (1 - alpha) xi_c + alpha h with alpha = 0, 0.1, ..., 1, the skill
  // still advancing; the goal moves towards b by at most Delta_d per tick (emit's rate limit).
  // Once alpha = 1 the goal pursues the operator's resampled path point and the takeover ends
  // (Direct) at the first tick where it reaches it, so direct teleoperation resumes without a
  // jump. While the rate limit binds the mode stays kTakeover with alpha reported as 1.
  const int i =
      refined_.rows() > 0 ? std::clamp<int>(step_, 0, static_cast<int>(refined_.rows()) - 1) : -1;
  const Eigen::VectorXd h = next_operator_point();
  const Eigen::VectorXd s =
      i >= 0 ? Eigen::VectorXd(refined_.row(i).transpose()) : (last_goal_ ? *last_goal_ : h);
  const double a = std::min(alpha_, 1.0);
  Eigen::VectorXd b = h;
  if (h.size() == 0) {
    b = s;
  } else if (a < 1.0 && s.size() == h.size()) {
    b = (1.0 - a) * s + a * h;
  }
  ++step_;
  const bool done = a >= 1.0 - 1e-9 && h.size() > 0 &&
                    (!last_goal_ || (h - *last_goal_).norm() <= params_.resample_step + 1e-12);
  if (done) {
    mode_ = ArbitrationMode::kDirect;
    alpha_ = 1.0;
    return emit(t_ns, h, 1.0);
  }
  Goal g = emit(t_ns, b, a);
  alpha_ += params_.alpha_step;
  if (alpha_ >= 1.0 - 1e-9) alpha_ = 1.0;
  return g;
}

}  // namespace sai::host::skill
