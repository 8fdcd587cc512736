#include "host/pour/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sai::host::pour {
namespace {

constexpr double kPi = std::numbers::pi;

double segment_area(double r, double x0) {
  if (x0 >= r) return 0.0;
  if (x0 <= -r) return kPi * r * r;
  return r * r * std::acos(x0 / r) - x0 * std::sqrt(r * r - x0 * x0);
}

// Cavity volume of an upright-axis cylinder below the plane through its lowest rim point.
double cylinder_capacity(double radius, double depth, double tilt) {
  const double c = std::cos(tilt), s = std::sin(tilt);
  const double h_lip = -radius * s + depth * c;
  constexpr int kSlices = 64;
  const double dz = depth / kSlices;
  double v = 0.0;
  for (int k = 0; k < kSlices; ++k) {
    const double z = (k + 0.5) * dz;
    if (s > 1e-9) {
      v += segment_area(radius, (z * c - h_lip) / s) * dz;
    } else {
      v += kPi * radius * radius * dz;
    }
  }
  return v;
}

class PolicyController final : public PourController {
 public:
  explicit PolicyController(const PolicyFile& f) : mlp_(f) {}
  void reset() override { mlp_.reset(); }
  PourCommand act(const PourObservation& o, double dt) override { return mlp_.act(o, dt); }
  std::string name() const override { return "policy"; }

 private:
  MlpPolicy mlp_;
};

class OpenLoopController final : public PourController {
 public:
  explicit OpenLoopController(const BaselineParams& p) : p_(p) {}
  void reset() override {
    angle_ = -1.0;
    held_ = 0.0;
    back_ = false;
  }
  PourCommand act(const PourObservation& o, double dt) override {
    if (angle_ < 0.0) {
      const double keep = std::max(0.0, p_.fill_ml * 1e-6 - o[8] / std::max(o[0], 0.1) * 1e-6);
      angle_ = tilt_keeping_volume(o[5], o[6], keep, 2.4);
    }
    PourCommand c{0.0, p_.translation_speed};
    const double tilt = o[11];
    if (back_) {
      c.rotation_speed = -p_.max_rotation_speed;
    } else if (tilt < angle_ - 1e-3) {
      c.rotation_speed = std::min(p_.open_loop_speed, (angle_ - tilt) / dt);
    } else {
      held_ += dt;
      if (held_ >= p_.open_loop_hold_s) back_ = true;
    }
    return c;
  }
  bool uses_stop_rule() const override { return false; }
  std::string name() const override { return "open_loop"; }

 private:
  BaselineParams p_;
  double angle_ = -1.0, held_ = 0.0;
  bool back_ = false;
};

class RegulatorController final : public PourController {
 public:
  explicit RegulatorController(const BaselineParams& p) : p_(p) {}
  void reset() override {}
  PourCommand act(const PourObservation& o, double) override {
    const double e = o[9];
    if (e <= p_.stop_threshold_g) return {-p_.max_rotation_speed, p_.translation_speed};
    const double w = p_.regulator_speed * std::clamp(e / p_.regulator_slow_g, 0.0, 1.0);
    return {std::max(w, p_.regulator_min_speed), p_.translation_speed};
  }
  std::string name() const override { return "regulator"; }

 private:
  BaselineParams p_;
};

// Derivative of the filtered weight (g/s), smoothed by a first-order filter (0.2 s).
class Rate {
 public:
  void reset() { have_ = false, rate_ = 0.0; }
  double update(double w, double dt) {
    if (have_ && dt > 0.0) {
      const double raw = (w - last_) / dt;
      rate_ += (raw - rate_) * std::min(1.0, dt / 0.2);
    }
    have_ = true;
    last_ = w;
    return rate_;
  }

 private:
  bool have_ = false;
  double last_ = 0.0, rate_ = 0.0;
};

class PdController final : public PourController {
 public:
  explicit PdController(const BaselineParams& p) : p_(p) {}
  void reset() override { rate_.reset(); }
  PourCommand act(const PourObservation& o, double dt) override {
    const double wdot = rate_.update(o[7], dt);
    if (o[9] <= p_.stop_threshold_g) return {-p_.max_rotation_speed, p_.translation_speed};
    const double w = p_.pd_kp * o[9] - p_.pd_kd * wdot;
    return {std::clamp(w, -p_.max_rotation_speed, p_.max_rotation_speed), p_.translation_speed};
  }
  std::string name() const override { return "pd"; }

 private:
  BaselineParams p_;
  Rate rate_;
};

class FlowController final : public PourController {
 public:
  explicit FlowController(const BaselineParams& p) : p_(p) {}
  void reset() override {
    rate_.reset();
    stopped_ = false;
  }
  PourCommand act(const PourObservation& o, double dt) override {
    const double q = std::max(0.0, rate_.update(o[7], dt));
    if (!stopped_ && o[7] + q * p_.flow_lag_s >= o[8]) stopped_ = true;
    PourCommand c{0.0, p_.translation_speed};
    if (stopped_) {
      c.rotation_speed = -p_.max_rotation_speed;
    } else {
      const double ref = std::clamp(o[9] / p_.flow_approach_s, 0.0, p_.flow_max_gps);
      c.rotation_speed =
          std::clamp(p_.flow_gain * (ref - q), -p_.max_rotation_speed, p_.max_rotation_speed);
    }
    return c;
  }
  std::string name() const override { return "flow"; }

 private:
  BaselineParams p_;
  Rate rate_;
  bool stopped_ = false;
};

}  // namespace

double tilt_keeping_volume(double diameter, double depth, double keep_m3, double max_tilt) {
  const double r = 0.5 * diameter;
  if (cylinder_capacity(r, depth, 0.0) <= keep_m3) return 0.0;
  if (cylinder_capacity(r, depth, max_tilt) >= keep_m3) return max_tilt;
  double lo = 0.0, hi = max_tilt;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cylinder_capacity(r, depth, mid) > keep_m3 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Result<std::unique_ptr<PourController>> make_controller(const std::string& name,
                                                        const BaselineParams& p,
                                                        const PolicyFile* policy) {
  std::unique_ptr<PourController> c;
  if (name == "policy") {
    if (policy == nullptr) {
      return make_error(ErrorCode::kInvalidArgument, "controller 'policy' needs a policy file");
    }
    c = std::make_unique<PolicyController>(*policy);
  } else if (name == "open_loop") {
    c = std::make_unique<OpenLoopController>(p);
  } else if (name == "regulator") {
    c = std::make_unique<RegulatorController>(p);
  } else if (name == "pd") {
    c = std::make_unique<PdController>(p);
  } else if (name == "flow") {
    c = std::make_unique<FlowController>(p);
  } else {
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown controller '" + name + "' (policy, pd, open_loop, regulator, flow)");
  }
  c->reset();
  return c;
}

}  // namespace sai::host::pour
