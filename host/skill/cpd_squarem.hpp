// SQUAREM (Varadhan & Roland 2008, SqS3) for CPD's rigid and affine EM on the full sets
// (internal to cpd.cpp; CpdOptions::accelerate). theta = (linear map, translation, log sigma^2).
//
// After two EM steps theta0 -> theta1 -> theta2 the next E-step is evaluated at
// theta0 - 2 a r + a^2 v (r = theta1 - theta0, v = theta2 - 2 theta1 + theta0,
// a = -max(1, min(kMaxStep, |r| / |v|))); the point is kept only if its objective is <= the one at
// theta1, otherwise EM goes on from theta2 (one E-step lost). So the objectives of the accepted
// E-steps never increase, and the driver never ends on an extrapolated point (restore()).
#pragma once

#include "host/skill/cpd_m_step.hpp"

namespace sai::host::skill {

class Squarem {
 public:
  // The largest step length |alpha| (1 = the plain EM step); docs/studies/cpd.md.
  static constexpr double kMaxStep = 4.0;

  // The E-step at the extrapolated point gave `nll`: true = keep it (continue with its M-step);
  // false = rejected, p and sigma2 are back at theta2 = F(theta1), and the driver's previous
  // objective is theta1's, rejected_previous().
  bool extrapolated() const { return phase_ == Phase::kExtrapolated; }
  bool accept(double nll, LinearParams& p, double& sigma2);
  double rejected_previous() const { return nll1_; }

  // Before an M-step, after the E-step at (p, sigma2) gave `nll`.
  void before_m_step(const LinearParams& p, double sigma2, double nll);
  // After the M-step (p, sigma2 its output): may move p and sigma2 to an extrapolated point;
  // true when it did (the next E-step tests it).
  bool after_m_step(LinearParams& p, double& sigma2, double min_sigma2);
  // The registration stopped with an untested extrapolated point in p: back to theta2.
  void restore(LinearParams& p, double& sigma2) const;

 private:
  struct Theta {
    LinearParams p;
    double log_s2 = 0.0;
  };
  enum class Phase { kAtTheta0, kAtTheta1, kExtrapolated };
  static Theta save(const LinearParams& p, double sigma2);
  static void load(const Theta& t, LinearParams& p, double& sigma2);

  Theta t0_, t1_, t2_;
  Phase phase_ = Phase::kAtTheta0;
  double nll1_ = 0.0;  // the objective at theta1
};

}  // namespace sai::host::skill
