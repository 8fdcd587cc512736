#include "host/skill/cpd_squarem.hpp"

#include <algorithm>
#include <cmath>

namespace sai::host::skill {

Squarem::Theta Squarem::save(const LinearParams& p, double sigma2) { return {p, std::log(sigma2)}; }

void Squarem::load(const Theta& t, LinearParams& p, double& sigma2) {
  p = t.p;
  sigma2 = std::exp(t.log_s2);
}

bool Squarem::accept(double nll, LinearParams& p, double& sigma2) {
  if (!(nll <= nll1_)) {  // not monotone: back to the EM step theta2 = F(theta1)
    load(t2_, p, sigma2);
    phase_ = Phase::kAtTheta0;
    return false;
  }
  return true;  // the M-step from here starts the next cycle (this point is its theta0)
}

void Squarem::before_m_step(const LinearParams& p, double sigma2, double nll) {
  if (phase_ == Phase::kAtTheta1) {
    nll1_ = nll;
    t1_ = save(p, sigma2);
  } else {
    t0_ = save(p, sigma2);
  }
}

bool Squarem::after_m_step(LinearParams& p, double& sigma2, double min_sigma2) {
  if (phase_ != Phase::kAtTheta1) {
    phase_ = Phase::kAtTheta1;
    return false;
  }
  // theta2 = F(theta1) is in p. Step alpha = -|r| / |v| (SqS3), alpha = -1 gives theta2.
  t2_ = save(p, sigma2);
  const Eigen::MatrixXd rl = t1_.p.linear - t0_.p.linear,
                        vl = t2_.p.linear - 2 * t1_.p.linear + t0_.p.linear;
  const Eigen::VectorXd rt = t1_.p.translation - t0_.p.translation,
                        vt = t2_.p.translation - 2 * t1_.p.translation + t0_.p.translation;
  const double rs = t1_.log_s2 - t0_.log_s2, vs = t2_.log_s2 - 2 * t1_.log_s2 + t0_.log_s2;
  const double nr = std::sqrt(rl.squaredNorm() + rt.squaredNorm() + rs * rs);
  const double nv = std::sqrt(vl.squaredNorm() + vt.squaredNorm() + vs * vs);
  const double alpha = nv > 0.0 ? std::max(-nr / nv, -kMaxStep) : -1.0;
  phase_ = Phase::kAtTheta0;
  if (!(alpha < -1.0)) return false;
  Theta tx = t2_;  // rotation and scale stay theta2's: only A, t, sigma^2 are extrapolated
  tx.p.linear = t0_.p.linear - 2 * alpha * rl + alpha * alpha * vl;
  tx.p.translation = t0_.p.translation - 2 * alpha * rt + alpha * alpha * vt;
  tx.log_s2 = t0_.log_s2 - 2 * alpha * rs + alpha * alpha * vs;
  if (!(tx.p.linear.allFinite() && tx.p.translation.allFinite() && std::isfinite(tx.log_s2) &&
        std::exp(tx.log_s2) > min_sigma2)) {
    return false;
  }
  load(tx, p, sigma2);
  phase_ = Phase::kExtrapolated;
  return true;
}

void Squarem::restore(LinearParams& p, double& sigma2) const { load(t2_, p, sigma2); }

}  // namespace sai::host::skill
