#include "host/skill/cpd.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "host/skill/cpd_m_step.hpp"
#include "host/skill/cpd_schedule.hpp"
#include "host/skill/cpd_squarem.hpp"
#include "host/skill/gauss_kernel.hpp"
#include "host/skill/gauss_transform.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::host::skill {
namespace {

// The transformation the EM driver fits: its M-step and T at any points.
class EmModel {
 public:
  virtual ~EmModel() = default;
  // From the E-step sums on the level's (x, y): the parameters, sigma2 and transformed = T(y).
  // false: the weighted source is rank-deficient (*rank; nothing changed).
  virtual bool m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
                      double& sigma2, Eigen::MatrixXd& transformed, int* rank) = 0;
  virtual Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const = 0;
  // The parameters SQUAREM extrapolates; null: not accelerated.
  virtual LinearParams* linear_params() { return nullptr; }
};

class RigidModel final : public EmModel {
 public:
  RigidModel(int d, bool with_scale) : with_scale_(with_scale) {
    p_.linear = Eigen::MatrixXd::Identity(d, d);
    p_.rotation = p_.linear;
    p_.translation = Eigen::VectorXd::Zero(d);
  }
  bool m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
              double& sigma2, Eigen::MatrixXd& transformed, int*) override {
    rigid_m_step(x, y, e, with_scale_, p_, sigma2, transformed);
    return true;
  }
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const override {
    return apply_linear(p_, points);
  }
  LinearParams* linear_params() override { return &p_; }
  const LinearParams& params() const { return p_; }

 private:
  bool with_scale_;
  LinearParams p_;
};

class AffineModel final : public EmModel {
 public:
  explicit AffineModel(int d) {
    p_.linear = Eigen::MatrixXd::Identity(d, d);
    p_.rotation = p_.linear;
    p_.translation = Eigen::VectorXd::Zero(d);
  }
  bool m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
              double& sigma2, Eigen::MatrixXd& transformed, int* rank) override {
    return affine_m_step(x, y, e, p_, sigma2, transformed, rank);
  }
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const override {
    return apply_linear(p_, points);
  }
  LinearParams* linear_params() override { return &p_; }
  const LinearParams& params() const { return p_; }

 private:
  LinearParams p_;
};

class NonRigidModel final : public EmModel {
 public:
  explicit NonRigidModel(const CpdOptions& o) : options_(o) {}
  bool m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const EStepSums& e,
              double& sigma2, Eigen::MatrixXd& transformed, int*) override {
    if (!kernel_) kernel_ = make_gauss_kernel(y, options_);  // y: the full source, every step
    nonrigid_m_step(x, y, e, options_.lambda, *kernel_, coefficients_, sigma2, transformed);
    return true;
  }
  // Only on the full level (non-rigid has no coarse levels): T(y) = transformed.
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const override { return points; }
  const Eigen::MatrixXd& coefficients() const { return coefficients_; }

 private:
  CpdOptions options_;
  std::unique_ptr<GaussKernelMatrix> kernel_;  // built at the first M-step
  Eigen::MatrixXd coefficients_;
};

// EM from fit.transformed (= T(y)) and sigma2, updating both, the model and the iteration counts:
// the E-step (a Gauss transform per level), the model's M-step, the coarse-to-fine schedule
// (coarse_levels 0: none) and, with `accelerate`, SQUAREM on the full level.
Result<CpdStop> run_em(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const CpdOptions& o,
                       int coarse_levels, std::int64_t start_ns, EmModel& model, double& sigma2,
                       CpdFit& fit) {
  CoarseToFine levels(x, y, coarse_levels, o.coarse_switch, sigma2);
  if (levels.has_coarse_levels()) fit.transformed = levels.y();  // T = identity so far
  const std::unique_ptr<GaussTransform> transform = make_gauss_transform(o.truncation);
  EStepSums e;
  double prev = std::numeric_limits<double>::infinity();
  CpdStop stop = CpdStop::kIterations;
  auto refine = [&] {  // T of the next level's source
    fit.transformed = model.apply(levels.next_y());
    levels.refine();
    transform->reset();
    prev = std::numeric_limits<double>::infinity();
  };
  LinearParams* lp = o.accelerate ? model.linear_params() : nullptr;
  Squarem squarem;
  bool pending = false;  // the model holds an extrapolated point (not an M-step's output)
  while (fit.iterations < o.max_iterations) {
    const bool coarse = levels.coarse();
    transform->e_step(levels.x(), fit.transformed, sigma2, o.w, e);
    fit.objective = e.neg_log_likelihood;
    ++fit.iterations;
    fit.coarse_iterations += coarse;
    if (lp != nullptr && squarem.extrapolated()) {
      if (!squarem.accept(fit.objective, *lp, sigma2)) {
        fit.transformed = model.apply(y);
        pending = false;
        prev = squarem.rejected_previous();
        continue;
      }
      prev = fit.objective;  // no stopping test: the change from theta1 is not one EM step's
    } else {
      if (std::abs(prev - fit.objective) <=
          levels.tolerance(o.tolerance) * std::abs(fit.objective)) {
        if (!coarse) {
          stop = CpdStop::kConverged;
          break;
        }
        refine();
        continue;
      }
      prev = fit.objective;
    }
    if (!(e.np > 1e-12)) {
      if (!coarse) {
        stop = CpdStop::kDegenerate;
        break;
      }
      refine();
      continue;
    }
    const bool accel = lp != nullptr && !coarse;
    if (accel) squarem.before_m_step(*lp, sigma2, fit.objective);
    double s2 = sigma2;
    int rank = 0;
    if (!model.m_step(levels.x(), levels.y(), e, s2, fit.transformed, &rank)) {
      if (!coarse) {
        return make_error(ErrorCode::kInvalidArgument,
                          "CPD affine: the source points are collinear/coplanar (rank " +
                              std::to_string(rank) + " < " + std::to_string(x.cols()) +
                              "); use the rigid transformation instead");
      }
      refine();  // a degenerate subsample: the full source decides
      continue;
    }
    pending = false;
    sigma2 = s2;
    if (!(sigma2 > o.min_sigma2) || !std::isfinite(sigma2)) {
      if (!coarse) {
        sigma2 = o.min_sigma2;
        stop = CpdStop::kConverged;  // exact fit (noise-free)
        break;
      }
      sigma2 = levels.refine_sigma2();  // the subsample fits exactly: refine from there
    }
    if (accel && squarem.after_m_step(*lp, sigma2, o.min_sigma2)) {
      fit.transformed = model.apply(y);
      pending = true;
    }
    if (coarse && sigma2 < levels.refine_sigma2()) refine();
    if (o.time_budget_s > 0.0 &&
        static_cast<double>(realtime::monotonic_ns() - start_ns) * 1e-9 > o.time_budget_s) {
      stop = CpdStop::kTimeBudget;
      break;
    }
  }
  if (pending) {  // stopped before the extrapolated point was tested: the EM step
    squarem.restore(*lp, sigma2);
    fit.transformed = model.apply(y);
  }
  // Stopped on a coarse level (iteration cap / time budget): T of the full source.
  if (levels.coarse()) fit.transformed = model.apply(y);
  return stop;
}

Result<void> validate(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const CpdOptions& o) {
  const long n = x.rows(), m = y.rows(), d = x.cols();
  if (n < 1 || m < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: both point sets need at least one point (target " + std::to_string(n) +
                          ", source " + std::to_string(m) + ")");
  }
  if (y.cols() != d || (d != 2 && d != 3)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: point sets must both be 2-D or 3-D (target " + std::to_string(d) +
                          " columns, source " + std::to_string(y.cols()) + ")");
  }
  if (!x.allFinite() || !y.allFinite()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: point sets contain NaN or Inf; drop those samples first");
  }
  if (!(o.w >= 0.0 && o.w < 1.0) || o.max_iterations < 1 || !(o.tolerance >= 0.0) ||
      !(o.beta > 0.0) || !(o.lambda > 0.0) || o.low_rank < 1 ||
      !(o.truncation >= 0.0 && o.truncation < 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "CPD: need 0 <= w < 1, max_iterations >= 1, tolerance >= 0, beta > 0, "
                      "lambda > 0, low_rank >= 1, 0 <= truncation < 1");
  }
  if (o.coarse_levels < 0 || o.coarse_levels > 8 ||
      !(o.coarse_switch > 0.0 && std::isfinite(o.coarse_switch))) {
    return make_error(ErrorCode::kInvalidArgument, "CPD: need 0 <= coarse_levels <= 8 (got " +
                                                       std::to_string(o.coarse_levels) +
                                                       ") and a finite coarse_switch > 0 (got " +
                                                       std::to_string(o.coarse_switch) + ")");
  }
  return {};
}

double initial_sigma2(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  // sum_{m,n} |x_n - y_m|^2 / (D M N) from first and second moments, O((M + N) D).
  const double n = static_cast<double>(x.rows());
  const double m = static_cast<double>(y.rows());
  const Eigen::VectorXd sx = x.colwise().sum();
  const Eigen::VectorXd sy = y.colwise().sum();
  const double total = m * x.squaredNorm() + n * y.squaredNorm() - 2.0 * sx.dot(sy);
  return std::max(0.0, total / (static_cast<double>(x.cols()) * m * n));
}

// Identical points (sigma^2 = 0 from the start): only a translation can be recovered.
Eigen::VectorXd mean_shift(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  return (x.colwise().mean() - y.colwise().mean()).transpose();
}

Result<void> check_finite(const CpdFit& fit) {
  if (!fit.transformed.allFinite()) {
    return make_error(
        ErrorCode::kInternal,
        "CPD: the registration diverged (non-finite result); check the inputs' scale");
  }
  return {};
}

// Validation, sigma^2's start, the degenerate start, EM: what every transformation shares.
// `degenerate(shift)` fills the result when every point coincides.
template <class ResultT, class Degenerate>
Result<bool> start_and_run(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const CpdOptions& o,
                           int coarse_levels, EmModel& model, ResultT& r, Degenerate degenerate) {
  if (auto v = validate(x, y, o); !v) return std::unexpected(v.error());
  const std::int64_t start_ns = realtime::monotonic_ns();
  r.transformed = y;
  double sigma2 = initial_sigma2(x, y);
  if (!(sigma2 > o.min_sigma2)) {
    degenerate(mean_shift(x, y));
    r.stop = CpdStop::kDegenerate;
    return false;
  }
  auto stop = run_em(x, y, o, coarse_levels, start_ns, model, sigma2, r);
  if (!stop) return std::unexpected(stop.error());
  r.stop = *stop;
  r.sigma2 = sigma2;
  if (auto f = check_finite(r); !f) return std::unexpected(f.error());
  return true;
}

}  // namespace

std::string_view to_string(CpdStop stop) {
  switch (stop) {
    case CpdStop::kConverged:
      return "converged";
    case CpdStop::kIterations:
      return "iteration cap";
    case CpdStop::kTimeBudget:
      return "time budget";
    case CpdStop::kDegenerate:
      return "degenerate (sigma^2 reached 0)";
  }
  return "unknown";
}

Eigen::MatrixXd RigidCpdResult::apply(const Eigen::MatrixXd& points) const {
  return (points * linear().transpose()).rowwise() + translation.transpose();
}

Eigen::MatrixXd AffineCpdResult::apply(const Eigen::MatrixXd& points) const {
  return (points * b.transpose()).rowwise() + translation.transpose();
}

Eigen::MatrixXd NonRigidCpdResult::apply(const Eigen::MatrixXd& points) const {
  if (coefficients.size() == 0) return points;
  return points + gauss_kernel(points, centres, beta) * coefficients;
}

Result<RigidCpdResult> cpd_rigid(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                 const CpdOptions& o) {
  const int d = static_cast<int>(x.cols());
  RigidCpdResult r;
  RigidModel model(d, o.scale);
  r.rotation = Eigen::MatrixXd::Identity(d, d);
  r.translation = Eigen::VectorXd::Zero(d);
  auto ran = start_and_run(x, y, o, o.coarse_levels, model, r, [&](const Eigen::VectorXd& t) {
    r.translation = t;
    r.transformed = y.rowwise() + t.transpose();
  });
  if (!ran) return std::unexpected(ran.error());
  if (*ran) {
    r.rotation = model.params().rotation;
    r.scale = model.params().scale;
    r.translation = model.params().translation;
  }
  return r;
}

Result<AffineCpdResult> cpd_affine(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                   const CpdOptions& o) {
  const int d = static_cast<int>(x.cols());
  AffineCpdResult r;
  AffineModel model(d);
  r.b = Eigen::MatrixXd::Identity(d, d);
  r.translation = Eigen::VectorXd::Zero(d);
  auto ran = start_and_run(x, y, o, o.coarse_levels, model, r, [&](const Eigen::VectorXd& t) {
    r.translation = t;
    r.transformed = y.rowwise() + t.transpose();
  });
  if (!ran) return std::unexpected(ran.error());
  if (*ran) {
    r.b = model.params().linear;
    r.translation = model.params().translation;
  }
  return r;
}

Result<NonRigidCpdResult> cpd_nonrigid(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                       const CpdOptions& o) {
  NonRigidCpdResult r;
  r.beta = o.beta;
  r.centres = y;
  r.coefficients = Eigen::MatrixXd::Zero(y.rows(), y.cols());
  NonRigidModel model(o);
  // Non-rigid always runs on the full sets (a coarse start moved its fixed point along the curve;
  // docs/studies/cpd.md).
  auto ran = start_and_run(x, y, o, 0, model, r, [&](const Eigen::VectorXd& t) {
    // Every point coincides: the shift as a field, G W = t on the (coinciding) centres.
    r.coefficients = Eigen::MatrixXd::Zero(y.rows(), y.cols()).rowwise() +
                     (t / static_cast<double>(y.rows())).transpose();
    r.transformed = y.rowwise() + t.transpose();
  });
  if (!ran) return std::unexpected(ran.error());
  if (*ran && model.coefficients().size() != 0) r.coefficients = model.coefficients();
  return r;
}

}  // namespace sai::host::skill
